"""The study's plots say what they compare: Figures 1 and 2 name our rank and
image counts beside the paper's and say when they are not like with like, Figure 3's panels
their ranks, mode and images.

    /usr/bin/python3 tests/study_plots_test.py STUDY_DIR   (the end-to-end test's study)

Runs tools/study_plots.py's helpers on it, then the script itself, which must write all
four plots.
"""
import os
import subprocess
import sys

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, "..", "tools"))
import study_plots  # noqa: E402

study = sys.argv[1]
fig1, fig2 = study_plots.first_phase_scale(study)
assert fig1 == "ours: 2 ranks, 6 images (measured)", fig1
assert fig2 == "ours: 2 ranks, 6 images (measured)", fig2
about = study_plots.read_about(os.path.join(study, "figure3", "imbalanced-cinema.json"), 6)
assert about == "\n2 ranks (measured), 6 images 64x64", repr(about)
assert study_plots.read_about(os.path.join(study, "figure3", "nothing.json"), 6) == "\n6 images"
# 2 ranks at 6 images are not the paper's 512 at 100: Figures 1 and 2 say so on the plot.
assert not study_plots.like_the_paper(study, study_plots.PAPER_IMAGES)
assert "not like with like" in study_plots.unlike(study, None)
scale = study_plots.about_of(os.path.join(study, "figure3", "imbalanced-cinema.json"))
assert scale["ranks"] == 2 and scale["mode"] == "measured", scale
out = subprocess.run(["/usr/bin/python3", os.path.join(here, "..", "tools", "study_plots.py"),
                      study], capture_output=True, text=True)
assert out.returncode == 0, out.stderr
for name in ("figure1", "figure2", "figure3", "speedups"):
    assert os.path.exists(os.path.join(study, "plots", name + ".png")), (name, out.stdout)
print("study plots: labelled")
