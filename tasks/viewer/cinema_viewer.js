// The viewer of a Cinema Spec D database (data.csv beside the images), as
// cinesched writes it into every database: no network, no libraries.
//
// Browsers refuse a page opened from file:// the reading of other files, so
// data.csv.js (written beside data.csv, with its text) is read first; over
// http the page reads data.csv itself when data.csv.js is absent.
"use strict";

(function () {
  const state = {
    columns: [],     // parameter columns, in data.csv's order (FILE excluded)
    fileColumn: "",  // the first FILE column
    rows: [],        // {values: {column: text}, file: "..."}
    sliders: [],     // parameter columns other than phi and theta
    current: null,   // the row shown
    target: null,    // the direction asked for by drag or keys, {phi, theta} in degrees
    selected: {},    // slider column -> value shown
  };

  function parseCsv(text) {
    const lines = text.split(/\r?\n/).filter((l) => l.length > 0);
    if (lines.length < 1) throw new Error("data.csv is empty");
    const header = lines[0].split(",");
    const files = header.map((c, i) => [c, i]).filter(([c]) => c === "FILE" || c.startsWith("FILE"));
    if (files.length === 0) throw new Error("data.csv has no FILE column");
    const fileIndex = files[0][1];
    state.fileColumn = header[fileIndex];
    state.columns = header.filter((c, i) => i < fileIndex);
    state.rows = lines.slice(1).map((line, n) => {
      const cells = line.split(",");
      if (cells.length !== header.length)
        throw new Error("data.csv row " + (n + 1) + " has " + cells.length + " cells for " +
                        header.length + " columns");
      const values = {};
      state.columns.forEach((c, i) => { values[c] = cells[i]; });
      return { values, file: cells[fileIndex] };
    });
    if (state.rows.length === 0) throw new Error("data.csv has no rows");
  }

  const hasAngles = () => state.columns.includes("phi") && state.columns.includes("theta");

  // The distinct values of a column, numerically sorted where they are numbers.
  function valuesOf(column) {
    const seen = [...new Set(state.rows.map((r) => r.values[column]))];
    const numeric = seen.every((v) => v !== "" && !isNaN(Number(v)));
    return numeric ? seen.sort((a, b) => Number(a) - Number(b)) : seen.sort();
  }

  function unit(phi, theta) {
    const p = (phi * Math.PI) / 180, t = (theta * Math.PI) / 180;
    return [Math.sin(t) * Math.cos(p), Math.sin(t) * Math.sin(p), Math.cos(t)];
  }

  // The rows that match every slider; of those, the one whose direction is
  // nearest the target (ties: the first in data.csv).
  function choose() {
    const matching = state.rows.filter((r) =>
      state.sliders.every((c) => r.values[c] === state.selected[c]));
    if (matching.length === 0) return null;
    if (!hasAngles() || !state.target) return matching[0];
    const want = unit(state.target.phi, state.target.theta);
    let best = null, bestDot = -2;
    for (const r of matching) {
      const u = unit(Number(r.values.phi), Number(r.values.theta));
      const d = u[0] * want[0] + u[1] * want[1] + u[2] * want[2];
      if (d > bestDot + 1e-12) { best = r; bestDot = d; }
    }
    return best;
  }

  function show() {
    const row = choose();
    if (!row) return;
    state.current = row;
    const img = document.getElementById("image");
    if (/\.exr$/i.test(row.file)) {
      // Explorable images (depth, scalar, normals) are for recolouring, which
      // browsers cannot decode: say how to make a browsable copy.
      document.getElementById("error").textContent =
        "These are OpenEXR images (depth, scalar, normal) to be coloured afterwards; " +
        "`cinesched recolour DB --out DIR` writes a browsable copy.";
      img.removeAttribute("src");
    } else if (img.getAttribute("src") !== row.file) {
      img.setAttribute("src", row.file);
    }
    img.dataset.file = row.file;
    document.getElementById("parameters").textContent =
      state.columns.map((c) => c + "=" + row.values[c]).join("  ");
    document.getElementById("file").textContent = state.fileColumn + ": " + row.file;
    for (const c of state.sliders) {
      const label = document.getElementById("value-" + c);
      if (label) label.textContent = row.values[c];
    }
    document.title = "Cinema: " + row.file;
  }

  function wrapPhi(phi) { return ((phi % 360) + 360) % 360; }

  function turn(dphi, dtheta) {
    const t = state.target;
    let theta = t.theta + dtheta, phi = t.phi + dphi;
    // Over a pole: come down the other side.
    if (theta < 0) { theta = -theta; phi += 180; }
    if (theta > 180) { theta = 360 - theta; phi += 180; }
    state.target = { phi: wrapPhi(phi), theta };
    show();
  }

  // One arrow key press moves to another view: the smallest step of the
  // target, along the key's direction, that reaches a different row.
  function step(dphi, dtheta) {
    const before = state.current;
    const start = { ...state.target };
    for (let k = 1; k <= 180; ++k) {
      state.target = start;
      turn(dphi * k, dtheta * k);
      if (state.current !== before) break;
    }
    // The next step starts from the view reached, not from between views.
    if (state.current) {
      state.target = { phi: Number(state.current.values.phi),
                       theta: Number(state.current.values.theta) };
    }
  }

  // True if the rows' values of `columns` fix their value of `column`.
  function determines(columns, column) {
    const seen = new Map();
    for (const r of state.rows) {
      const key = columns.map((c) => r.values[c]).join("\u0001");
      if (seen.has(key) && seen.get(key) !== r.values[column]) return false;
      seen.set(key, r.values[column]);
    }
    return true;
  }

  // A slider for each column the camera does not fix, unless the sliders
  // before it fix it already: time gets one, while a view number (fixed by
  // phi and theta) or the cycle (fixed by time) is only shown.
  function buildSliders() {
    const controls = document.getElementById("controls");
    const angles = hasAngles() ? ["phi", "theta"] : [];
    state.sliders = [];
    for (const c of state.columns) {
      if (angles.includes(c) || determines(angles, c)) continue;
      if (state.sliders.length > 0 && determines(state.sliders, c)) continue;
      state.sliders.push(c);
    }
    for (const c of state.sliders) {
      const values = valuesOf(c);
      state.selected[c] = values[0];
      if (values.length < 2) continue;
      const label = document.createElement("label");
      label.textContent = c + " ";
      const input = document.createElement("input");
      input.type = "range";
      input.min = "0";
      input.max = String(values.length - 1);
      input.step = "1";
      input.value = "0";
      input.id = "slider-" + c;
      input.addEventListener("input", () => {
        state.selected[c] = values[Number(input.value)];
        show();
      });
      const value = document.createElement("span");
      value.id = "value-" + c;
      label.append(input, " ", value);
      controls.append(label);
    }
  }

  function wire() {
    const stage = document.getElementById("stage");
    let drag = null;
    stage.addEventListener("pointerdown", (e) => {
      drag = { x: e.clientX, y: e.clientY, target: { ...state.target } };
      stage.classList.add("dragging");
      stage.setPointerCapture(e.pointerId);
    });
    stage.addEventListener("pointermove", (e) => {
      if (!drag || !hasAngles()) return;
      // Half a degree a pixel: dragging right turns the object right.
      state.target = drag.target;
      turn(-(e.clientX - drag.x) * 0.5, -(e.clientY - drag.y) * 0.5);
    });
    const end = () => { drag = null; stage.classList.remove("dragging"); };
    stage.addEventListener("pointerup", end);
    stage.addEventListener("pointercancel", end);
    document.addEventListener("keydown", (e) => {
      // Arrow keys on a focused slider move the slider.
      if (!hasAngles() || e.target instanceof HTMLInputElement) return;
      const moves = { ArrowLeft: [1, 0], ArrowRight: [-1, 0], ArrowUp: [0, -1], ArrowDown: [0, 1] };
      const m = moves[e.key];
      if (!m) return;
      e.preventDefault();
      step(m[0], m[1]);
    });
  }

  function start(text) {
    parseCsv(text);
    const name = decodeURIComponent(location.pathname.split("/").slice(-2, -1)[0] || "");
    document.getElementById("title").textContent = name || "Cinema database";
    buildSliders();
    const first = state.rows[0];
    state.target = hasAngles()
      ? { phi: Number(first.values.phi), theta: Number(first.values.theta) }
      : null;
    wire();
    show();
    window.cinemaViewer = state;  // for tests and the curious
  }

  function fail(error) {
    document.getElementById("error").textContent = "Cannot show this database: " + error.message;
    throw error;
  }

  if (typeof window.cinemaDataCsv === "string") {
    try { start(window.cinemaDataCsv); } catch (e) { fail(e); }
  } else {
    fetch("data.csv")
      .then((r) => { if (!r.ok) throw new Error("data.csv: HTTP " + r.status); return r.text(); })
      .then(start)
      .catch(fail);
  }
})();
