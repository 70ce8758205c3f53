#!/usr/bin/python3
"""Plots of a `cinesched study` output directory.

Usage: /usr/bin/python3 tools/study_plots.py DIR

Reads (each optional; a missing or empty one is reported on stderr and its
plot skipped):
  DIR/figure3/<workload>-<camera>.csv
      image,slowest_rank,slowest_rank_seconds,limiting_rank,limiting_rank_seconds
  DIR/tables/figure2.csv   workload,image_type,algorithm,camera,ours,paper,ratio
  DIR/tables/figure1.csv   image_type,algorithm,ours,paper,ratio
  DIR/results.csv          phase,mode,policy,workload,camera,image_type,images,
                           resolution,ranks,budget,speedup_over_traditional,...

Writes DIR/plots/figure3.png, figure2.png, figure1.png and speedups.png, and
prints "wrote PATH" for each.

Exit status: 0 when every input present was plotted (also when none was
present), 1 when an input was present but could not be plotted (unreadable,
or lacking a required column), 2 when DIR is not a directory.
"""

import csv
import glob
import json
import math
import os
import sys
import textwrap

import matplotlib

matplotlib.use("Agg")  # headless: no display on CI or the study machines
import matplotlib.pyplot as plt  # noqa: E402  (must follow matplotlib.use)
from matplotlib.patches import Patch  # noqa: E402
import numpy as np  # noqa: E402

PROG = "study_plots"
DPI = 120
MAX_GROUPS = 40  # beyond this a bar chart's labels become unreadable
SIMULATED_HATCH = "//"
PAPER_HATCH = "//"


class InputError(Exception):
    """An input that exists but cannot be plotted."""


def warn(message):
    print(f"{PROG}: {message}", file=sys.stderr)


def number(text):
    """A float, or None for an empty, unparsable or non-finite field.

    The study writes an empty field where a value is unknown (e.g. the paper
    has no figure for a configuration); such a bar is left out, not drawn as 0.
    """
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


def read_rows(path, required, skipped):
    """The rows of a CSV as dicts, or None if the file is missing or has no rows
    (said on stderr, with `skipped`: what is left out for it).

    Raises InputError when the file has rows but lacks a required column, so
    a format change in the study shows up as an error rather than an empty plot.
    """
    if not os.path.isfile(path):
        warn(f"{path} is missing: skipping {skipped}")
        return None
    try:
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            header = [h.strip() for h in (reader.fieldnames or [])]
            rows = [{(k or "").strip(): (v or "").strip() for k, v in row.items()}
                    for row in reader]
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise InputError(f"cannot read {path}: {e}") from e
    if not rows:
        warn(f"{path} is empty: skipping {skipped}")
        return None
    missing = [c for c in required if c not in header]
    if missing:
        raise InputError(f"{path} lacks column(s) {', '.join(missing)}")
    return rows


def unique(values):
    """Values in order of first appearance, without repeats."""
    return list(dict.fromkeys(values))


def algorithm_key(text):
    """Sorts algorithm ids numerically when they are numbers ("2" < "10")."""
    value = number(text)
    return (0, value, text) if value is not None else (1, 0.0, text)


def lighter(color, amount=0.55):
    """The colour blended towards white, for the paper's bars beside ours."""
    r, g, b = matplotlib.colors.to_rgb(color)
    return (r + (1 - r) * amount, g + (1 - g) * amount, b + (1 - b) * amount)


def palette(n):
    cmap = plt.get_cmap("tab10" if n <= 10 else "tab20")
    return [cmap(i % cmap.N) for i in range(n)]


def save(fig, out_dir, name):
    # Made here, not up front, so a study directory with nothing to plot is
    # left as it was.
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, name)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    print(f"wrote {path}")
    return path


def legend_on_top(fig, handles, ncol, note=""):
    """One legend above all subplots, in as many of `ncol` columns as fit the
    figure's width, and `note` (what every panel shares or where they differ)
    under it, wrapped to the width; tight_layout keeps room for both."""
    renderer = fig.canvas.get_renderer()
    for columns in range(max(1, ncol), 0, -1):
        legend = fig.legend(handles=handles, loc="upper center", ncol=columns,
                            frameon=False)
        box = legend.get_window_extent(renderer)
        if box.width <= 0.98 * fig.bbox.width or columns == 1:
            break
        legend.remove()
    top = box.height + 8
    if note:
        text = fig.text(0.5, 1 - top / fig.bbox.height, note, ha="center", va="top",
                        fontsize=9)
        wrap_to_width(text, fig, renderer)
        top += text.get_window_extent(renderer).height + 6
    fig.tight_layout(rect=(0, 0, 1, 1 - top / fig.bbox.height))


def wrap_to_width(text, fig, renderer, share=0.96):
    """Breaks a figure text (or an axes title) into lines at spaces until each
    fits `share` of the figure's width: a long title is wrapped, not clipped at
    the figure's edge."""
    for paragraph_width in range(120, 20, -4):
        if text.get_window_extent(renderer).width <= share * fig.bbox.width:
            return
        lines = text.get_text().split("\n")
        text.set_text("\n".join(textwrap.fill(line, paragraph_width) for line in lines))


def label_groups(ax, labels):
    ax.set_xticks(np.arange(len(labels)))
    # Many groups only fit side by side when slanted.
    if len(labels) > 8:
        ax.set_xticklabels(labels, rotation=45, ha="right", fontsize=8)
    else:
        ax.set_xticklabels(labels, fontsize=9)
    ax.set_xlim(-0.6, len(labels) - 0.4)


def baseline(ax):
    ax.axhline(1.0, color="black", linestyle="--", linewidth=0.8, zorder=0)


# --- Figure 3 ---------------------------------------------------------------

FIGURE3_COLUMNS = ("image", "slowest_rank_seconds", "limiting_rank_seconds")


def milliseconds(seconds):
    # NaN, not None: matplotlib breaks the line there instead of failing.
    return np.nan if seconds is None else seconds * 1e3


def read_about(path, images):
    """A Figure 3 panel's ranks, mode and image count, as a title's second line,
    from the .json the study writes beside its CSV (its image count alone
    without one)."""
    a = about_of(path)
    if a is None:
        return f"\n{images} images"
    return f"\n{a['ranks']} ranks ({a['mode']}), {a['images']} images {a['resolution']}"


def about_of(path):
    """The .json beside a Figure 3 CSV (ranks, mode, images, resolution,
    image_type), or None without a readable one."""
    try:
        with open(path, encoding="utf-8") as f:
            a = json.load(f)
        return {k: a[k] for k in ("ranks", "mode", "images", "resolution")} | {
            "image_type": a.get("image_type", "")}
    except (OSError, ValueError, KeyError, TypeError):
        return None


def first_phase_scale(study_dir):
    """'ours: R ranks, N images (mode)' of the rows of results.csv's first
    phase (the one Figures 1 and 2 are made of), `most` images for Figure 2;
    '' when results.csv is not there."""
    path = os.path.join(study_dir, "results.csv")
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except (OSError, csv.Error, UnicodeDecodeError):
        return "", ""
    if not rows or "phase" not in rows[0]:
        return "", ""
    phase = [r for r in rows if r.get("phase") == rows[0]["phase"]]

    def listed(values):
        values = sorted({int(v) for v in values if (v or "").isdigit()})
        return ", ".join(str(v) for v in values) or "?"

    ranks = listed(r.get("ranks") for r in phase)
    modes = " and ".join(sorted({r.get("mode", "") for r in phase}))
    images = [int(r["images"]) for r in phase if (r.get("images") or "").isdigit()]
    most = max(images) if images else "?"
    all_images = listed(r.get("images") for r in phase)
    return (f"ours: {ranks} ranks, {all_images} images ({modes})",
            f"ours: {ranks} ranks, {most} images ({modes})")


PAPER_RANKS = 512  # the paper's phase 1 (Figures 1 and 2): 512 ranks
PAPER_IMAGES = 100  # its Figure 2 is at 100 images; Figure 1 averages 20-100


def like_the_paper(study_dir, images):
    """Whether results.csv's first phase ran at the paper's scale: its 512 ranks
    alone and, if `images` is given, at that image count (Figure 2's 100)."""
    try:
        with open(os.path.join(study_dir, "results.csv"), newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    except (OSError, csv.Error, UnicodeDecodeError):
        return False
    if not rows or "phase" not in rows[0]:
        return False
    phase = [r for r in rows if r.get("phase") == rows[0]["phase"]]
    ranks = {r.get("ranks") for r in phase}
    most = max((int(r["images"]) for r in phase if (r.get("images") or "").isdigit()),
               default=None)
    return ranks == {str(PAPER_RANKS)} and (images is None or most == images)


def unlike(study_dir, images):
    """What a title adds when ours and the paper's bars are of different scales."""
    return "" if like_the_paper(study_dir, images) else (
        "\nnot like with like: our rank and image counts are not the paper's")


def plot_figure3(study_dir, out_dir):
    paths = sorted(glob.glob(os.path.join(study_dir, "figure3", "*.csv")))
    if not paths:
        warn(f"no {os.path.join(study_dir, 'figure3', '*.csv')}: skipping figure3.png")
        return None
    series = {}  # (workload, camera) -> (images, slowest ms, limiting ms)
    about = {}  # (workload, camera) -> what the panel is of, for its title
    scales = set()  # (ranks, mode, images, resolution, image type) of the panels
    for path in paths:
        stem = os.path.splitext(os.path.basename(path))[0]
        # Workload names have no '-', camera names may (inverse-cinema).
        workload, sep, camera = stem.partition("-")
        if not sep or not workload or not camera:
            warn(f"{path}: name is not <workload>-<camera>.csv, skipped")
            continue
        rows = read_rows(path, FIGURE3_COLUMNS, "it in figure3.png")
        if rows is None:
            continue
        points = sorted((number(r["image"]), number(r["slowest_rank_seconds"]),
                         number(r["limiting_rank_seconds"])) for r in rows
                        if number(r["image"]) is not None)
        about[(workload, camera)] = read_about(os.path.splitext(path)[0] + ".json", len(points))
        scale = about_of(os.path.splitext(path)[0] + ".json")
        if scale is not None:
            scales.add((scale["ranks"], scale["mode"], scale["images"], scale["resolution"],
                        scale["image_type"]))
        series[(workload, camera)] = ([p[0] for p in points],
                                      [milliseconds(p[1]) for p in points],
                                      [milliseconds(p[2]) for p in points])
    if not series:
        warn("no usable figure3 file: skipping figure3.png")
        return None

    workloads = sorted({w for w, _ in series})
    cameras = sorted({c for _, c in series})
    fig, axes = plt.subplots(len(workloads), len(cameras), squeeze=False,
                             figsize=(max(6.0, 4.2 * len(cameras)),
                                      2.9 * len(workloads) + 0.6))
    handles = None
    for i, workload in enumerate(workloads):
        for j, camera in enumerate(cameras):
            ax = axes[i][j]
            ax.set_title(f"{workload}, {camera}" + about.get((workload, camera), ""),
                         fontsize=9)
            if (workload, camera) not in series:
                ax.text(0.5, 0.5, "no data", ha="center", va="center",
                        transform=ax.transAxes, color="grey")
                ax.set_xticks([])
                ax.set_yticks([])
                continue
            images, slowest, limiting = series[(workload, camera)]
            # A1's line is drawn wider and beneath: where the rank slowest over
            # all images is also the slowest on an image, the two coincide and
            # the red edge still shows A1's line there instead of hiding it.
            a1, = ax.plot(images, slowest, color="tab:red", linewidth=2.4,
                          label="slowest rank per image (A1)", zorder=2)
            a2, = ax.plot(images, limiting, color="tab:blue", linewidth=1.0,
                          label="rank slowest over all images (A2-A4)", zorder=3)
            handles = handles or [a1, a2]
            if all(a == b or (math.isnan(a) and math.isnan(b))
                   for a, b in zip(slowest, limiting)):
                ax.set_title(ax.get_title() + "\none rank slowest on every image: lines coincide",
                             fontsize=9)
            # A little below 0: a rank without geometry renders in 0 ms, and a
            # line along the axis would otherwise be half cut off by it.
            ax.set_ylim(bottom=-0.03 * ax.get_ylim()[1])
            ax.grid(alpha=0.3)
            if i == len(workloads) - 1:
                ax.set_xlabel("image")
            if j == 0:
                ax.set_ylabel("render time (ms)")
    notes = []
    if len({(r, m) for r, m, _, _, _ in scales}) > 1:
        # Panels of different rank counts and modes side by side: say it above
        # them, not only in each title.
        notes.append("panels differ in scale: " + "; ".join(
            f"{r} ranks {m} ({n} images {res})"
            for r, m, n, res, _ in sorted(scales, key=lambda x: (x[0], x[1]))) +
            " (each title names its own)")
    types = sorted({t for _, _, _, _, t in scales if t})
    if types:
        notes.insert(0, f"{' and '.join(types)} images")
    legend_on_top(fig, handles, ncol=2, note="; ".join(notes))
    return save(fig, out_dir, "figure3.png")


# --- Figures 1 and 2: ours against the paper --------------------------------

def ours_vs_paper_bars(ax, groups, algorithms, values, colors):
    """Per group, for each algorithm, our bar then the paper's (lighter, hatched).

    values maps (group, algorithm) to (ours, paper); a None is left out.
    """
    nbars = 2 * len(algorithms)
    width = 0.8 / nbars
    x = np.arange(len(groups))
    for a, algorithm in enumerate(algorithms):
        for k, source in enumerate(("ours", "paper")):
            offset = (2 * a + k - (nbars - 1) / 2) * width
            heights = [values.get((g, algorithm), (None, None))[k] for g in groups]
            xs = [x[i] + offset for i, h in enumerate(heights) if h is not None]
            hs = [h for h in heights if h is not None]
            if source == "ours":
                ax.bar(xs, hs, width, color=colors[algorithm])
            else:
                ax.bar(xs, hs, width, color=lighter(colors[algorithm]),
                       edgecolor=colors[algorithm], hatch=PAPER_HATCH, linewidth=0.6)
    baseline(ax)
    ax.set_ylabel("speed-up over A1")
    ax.grid(axis="y", alpha=0.3)


def ours_vs_paper_handles(algorithms, colors):
    handles = []
    for algorithm in algorithms:
        handles.append(Patch(color=colors[algorithm], label=f"A{algorithm} ours"))
        handles.append(Patch(facecolor=lighter(colors[algorithm]),
                             edgecolor=colors[algorithm], hatch=PAPER_HATCH,
                             label=f"A{algorithm} paper"))
    return handles


def algorithm_colors(algorithms):
    return dict(zip(algorithms, palette(len(algorithms))))


FIGURE2_COLUMNS = ("workload", "image_type", "algorithm", "camera", "ours", "paper")


def plot_figure2(study_dir, out_dir):
    rows = read_rows(os.path.join(study_dir, "tables", "figure2.csv"), FIGURE2_COLUMNS,
                     "figure2.png")
    if rows is None:
        return None
    algorithms = sorted(unique(r["algorithm"] for r in rows), key=algorithm_key)
    colors = algorithm_colors(algorithms)
    image_types = sorted(unique(r["image_type"] for r in rows))
    per_type = []
    for image_type in image_types:
        subset = [r for r in rows if r["image_type"] == image_type]
        groups = unique((r["workload"], r["camera"]) for r in subset)
        values = {((r["workload"], r["camera"]), r["algorithm"]):
                  (number(r["ours"]), number(r["paper"])) for r in subset}
        per_type.append((image_type, groups, values))

    most = max(len(groups) for _, groups, _ in per_type)
    width = min(24.0, max(7.0, 0.25 * 2 * len(algorithms) * most + 1.5))
    fig, axes = plt.subplots(len(per_type), 1, squeeze=False,
                             figsize=(width, 3.6 * len(per_type) + 0.8))
    _, ours = first_phase_scale(study_dir)
    for ax, (image_type, groups, values) in zip(axes[:, 0], per_type):
        ours_vs_paper_bars(ax, groups, algorithms, values, colors)
        label_groups(ax, [f"{w}\n{c}" for w, c in groups])
        title = ax.set_title(f"{image_type} images; {ours or 'ours'}; paper: {PAPER_RANKS} "
                             f"ranks, {PAPER_IMAGES} images" + unlike(study_dir, PAPER_IMAGES),
                             fontsize=10)
        wrap_to_width(title, fig, fig.canvas.get_renderer())
    legend_on_top(fig, ours_vs_paper_handles(algorithms, colors),
                  ncol=2 * len(algorithms))
    return save(fig, out_dir, "figure2.png")


FIGURE1_COLUMNS = ("image_type", "algorithm", "ours", "paper")


def plot_figure1(study_dir, out_dir):
    rows = read_rows(os.path.join(study_dir, "tables", "figure1.csv"), FIGURE1_COLUMNS,
                     "figure1.png")
    if rows is None:
        return None
    algorithms = sorted(unique(r["algorithm"] for r in rows), key=algorithm_key)
    colors = algorithm_colors(algorithms)
    image_types = sorted(unique(r["image_type"] for r in rows))
    values = {(r["image_type"], r["algorithm"]): (number(r["ours"]), number(r["paper"]))
              for r in rows}
    width = max(6.0, 0.3 * 2 * len(algorithms) * len(image_types) + 1.5)
    fig, ax = plt.subplots(figsize=(min(24.0, width), 4.4))
    ours_vs_paper_bars(ax, image_types, algorithms, values, colors)
    label_groups(ax, image_types)
    ours, _ = first_phase_scale(study_dir)
    title = ax.set_title("speed-up over A1 per image type, averaged over the cells of each;\n"
                         f"{ours or 'ours'}; paper: {PAPER_RANKS} ranks, 20-100 images" +
                         unlike(study_dir, None), fontsize=10)
    wrap_to_width(title, fig, fig.canvas.get_renderer())
    legend_on_top(fig, ours_vs_paper_handles(algorithms, colors),
                  ncol=2 * len(algorithms))
    return save(fig, out_dir, "figure1.png")


# --- Every policy of results.csv --------------------------------------------

RESULTS_COLUMNS = ("phase", "mode", "policy", "workload", "camera", "image_type",
                   "images", "resolution", "ranks", "budget", "speedup_over_traditional")
# The factors a configuration label may be built from, with how each reads.
FACTORS = (("workload", "{}"), ("camera", "{}"), ("images", "{} images"),
           ("resolution", "{}"), ("ranks", "{} ranks"), ("budget", "budget {}"))


def plot_speedups(study_dir, out_dir):
    rows = read_rows(os.path.join(study_dir, "results.csv"), RESULTS_COLUMNS,
                     "speedups.png")
    if rows is None:
        return None
    policies = unique(r["policy"] for r in rows)
    colors = dict(zip(policies, palette(len(policies))))
    panels = []
    duplicates = 0
    for phase, image_type in unique((r["phase"], r["image_type"]) for r in rows):
        subset = [r for r in rows if r["phase"] == phase and r["image_type"] == image_type]
        varying = [(name, fmt) for name, fmt in FACTORS
                   if len({r[name] for r in subset}) > 1]
        # A phase mixing modes would otherwise put a measured and a simulated
        # row of the same configuration on one bar.
        if len({r["mode"] for r in subset}) > 1:
            varying.append(("mode", "{}"))

        def key(row, varying=varying):
            return tuple(row[name] for name, _ in varying)

        groups = unique(key(r) for r in subset)
        bars = {}  # (group, policy) -> (speed-up, simulated)
        for r in subset:
            if (key(r), r["policy"]) in bars:
                duplicates += 1
                continue
            bars[(key(r), r["policy"])] = (number(r["speedup_over_traditional"]),
                                           r["mode"] == "simulated")
        labels = [", ".join(fmt.format(v) for (_, fmt), v in zip(varying, g)) or phase
                  for g in groups]
        # What every bar of the panel shares, said once in its title.
        constant = [fmt.format(subset[0][name]) for name, fmt in FACTORS
                    if name in ("ranks", "images") and (name, fmt) not in varying]
        panels.append((phase + (": " + ", ".join(constant) if constant else ""), image_type,
                       groups, labels, bars))
    if duplicates:
        warn(f"results.csv: {duplicates} row(s) repeat a configuration and policy; "
             "the first of each is plotted")

    most = min(MAX_GROUPS, max(len(p[2]) for p in panels))
    width = min(24.0, max(7.0, 0.18 * len(policies) * most + 1.5))
    # Slanted labels of many groups need the extra height below the axes.
    fig, axes = plt.subplots(len(panels), 1, squeeze=False,
                             figsize=(width, (4.6 if most > 8 else 3.6) * len(panels) + 0.8))
    any_simulated = False
    for ax, (phase, image_type, groups, labels, bars) in zip(axes[:, 0], panels):
        title = f"{phase}, {image_type} images"
        if len(groups) > MAX_GROUPS:
            title += f" (first {MAX_GROUPS} of {len(groups)} configurations)"
            groups, labels = groups[:MAX_GROUPS], labels[:MAX_GROUPS]
        present = [p for p in policies if any((g, p) in bars for g in groups)]
        bar_width = 0.8 / max(1, len(present))
        simulated_here = False
        for k, policy in enumerate(present):
            offset = (k - (len(present) - 1) / 2) * bar_width
            for i, group in enumerate(groups):
                height, simulated = bars.get((group, policy), (None, False))
                if height is None:
                    continue
                simulated_here |= simulated
                # White hatch lines: the bar's own colour would hide them.
                ax.bar(i + offset, height, bar_width, color=colors[policy],
                       edgecolor="white" if simulated else colors[policy],
                       hatch=SIMULATED_HATCH if simulated else None, linewidth=0)
        if simulated_here:
            title += " (hatched: simulated)"
        any_simulated |= simulated_here
        wrap_to_width(ax.set_title(title, fontsize=10), fig, fig.canvas.get_renderer())
        baseline(ax)
        label_groups(ax, labels)
        ax.set_ylabel("speed-up over traditional")
        ax.grid(axis="y", alpha=0.3)
    handles = [Patch(color=colors[p], label=p) for p in policies]
    if any_simulated:
        handles.append(Patch(facecolor="grey", edgecolor="white", hatch=SIMULATED_HATCH,
                             label="hatched: simulated"))
    legend_on_top(fig, handles, ncol=len(handles))
    return save(fig, out_dir, "speedups.png")


def main(argv):
    if len(argv) != 2:
        print(f"usage: {argv[0]} DIR", file=sys.stderr)
        return 2
    study_dir = argv[1]
    if not os.path.isdir(study_dir):
        warn(f"{study_dir} is not a directory")
        return 2
    out_dir = os.path.join(study_dir, "plots")
    written, failed = 0, 0
    for plot in (plot_figure3, plot_figure2, plot_figure1, plot_speedups):
        try:
            path = plot(study_dir, out_dir)
        except InputError as e:
            warn(str(e))
            failed += 1
            continue
        written += path is not None
    if written == 0 and failed == 0:
        warn(f"no study output found in {study_dir}: nothing plotted")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
