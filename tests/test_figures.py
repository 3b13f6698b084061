"""Every figure vsme draws, rendered and judged as a reader sees it.

The reproduction (at reduced sizes: the same figures), a campaign summary and a
comparison (every figure they can have), ``vsme design --plot`` (with and without
notches), ``vsme fit --plot`` and ``vsme seek --plot`` run in this process with
``Figure.savefig`` watched; each figure must then:

* fit the report's 1000-pixel column at its resolution (so it is shown at its own size
  and its text keeps the size it was drawn at), and not be a strip (height at least 0.35
  of the width);
* have no text smaller than 7 points;
* label every axis (or share it with one that is);
* keep every legend off the data: no vertex of a drawn line inside a legend's box;
* show a probability on an axis from 0 to at most 1;
* draw a phase on one branch: every loop in ``(-360, 0]`` degrees at its first 0 dB crossing.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from vsme.cli.main import main
from vsme.report._style import DPI
from vsme.report.loop_figures import loop_phase_deg

ROOT = Path(__file__).resolve().parents[1]
MIN_FONT_PT = 7.0
MAX_PX = (1000, 1300)

#: [reproduce] sizes small enough for a test; every figure is still drawn.
TINY = """
[reproduce]
quick_sin_record_s = 0.012
quick_sin_runs = 1
quick_ol_record_s = 0.5
quick_random_seeks = 60
quick_calibration_seeks = 40
quick_tuning_seeks = 40
quick_readings_seeks = 40
quick_every_seek_seeks = 80
quick_ablation_seeks = 40
quick_sensitivity_seeks = 72
quick_sensitivity_damping_seeks = 40
strip_seeks = 4
quick_follow_records = 2
"""


def _axis_label(ax, which: str) -> str:
    return (ax.get_xlabel() if which == "x" else ax.get_ylabel()).strip()


def _shares(ax, which: str) -> list:
    g = ax.get_shared_x_axes() if which == "x" else ax.get_shared_y_axes()
    return [a for a in g.get_siblings(ax) if a is not ax]


def figure_problems(fig: Figure) -> list[str]:
    """What a reader would trip over in ``fig`` (module docstring); empty if nothing."""
    out: list[str] = []
    w, h = fig.get_size_inches() * DPI
    if w > MAX_PX[0] + 0.5 or h > MAX_PX[1] + 0.5:
        out.append(f"{w:.0f} x {h:.0f} px: larger than {MAX_PX[0]} x {MAX_PX[1]}")
    if h < 0.35 * w:
        out.append(f"{w:.0f} x {h:.0f} px: a strip (height below 0.35 of the width)")
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for t in fig.findobj(lambda a: hasattr(a, "get_text") and hasattr(a, "get_fontsize")):
        if t.get_visible() and t.get_text().strip() and t.get_fontsize() < MIN_FONT_PT - 1e-9:
            out.append(f"text {t.get_text()[:40]!r} at {t.get_fontsize():g} pt")
    axes = [a for a in fig.axes if a.get_visible() and a.get_label() != "<colorbar>"]
    for ax in axes:
        if not ax.lines and not ax.collections and not ax.patches and not ax.images:
            continue  # a frame for a legend or a note
        for which in "xy":
            labelled = _axis_label(ax, which) or any(_axis_label(s, which) for s in _shares(ax, which))
            ticks = (ax.xaxis if which == "x" else ax.yaxis).get_ticklabels()
            if not labelled and any(tl.get_text() for tl in ticks):
                out.append(f"axes {ax.get_title()[:30]!r}: no {which} label")
        for which, lim in (("x", ax.get_xlim()), ("y", ax.get_ylim())):
            lab = _axis_label(ax, which).lower()
            top = 100.0 if "(%" in lab else 1.0
            if "probability" in lab and not (min(lim) >= -1e-12 and max(lim) <= top * (1 + 1e-12)):
                out.append(f"{lab!r} axis shows {lim[0]:.3g} .. {lim[1]:.3g}: a probability lies in [0, {top:g}]")
        leg = ax.get_legend()
        if leg is not None and leg.get_visible():
            box = leg.get_window_extent(renderer)
            for ln in ax.lines:
                if not ln.get_visible():
                    continue
                xy = ln.get_xydata()
                xy = xy[np.all(np.isfinite(xy), axis=1)]
                if not xy.size:
                    continue
                px = ln.get_transform().transform(xy)
                inside = (px[:, 0] > box.x0) & (px[:, 0] < box.x1) & (px[:, 1] > box.y0) & (px[:, 1] < box.y1)
                if np.any(inside):
                    out.append(f"the legend of {ax.get_title()[:30] or ax.get_ylabel()[:30]!r} covers "
                               f"{int(inside.sum())} points of {ln.get_label()[:30]!r}")
                    break
    return out


@pytest.fixture(scope="module")
def drawn(tmp_path_factory) -> dict[str, list[str]]:
    """Every figure of every command, with its problems (file name -> list)."""
    tmp = tmp_path_factory.mktemp("figures")
    seen: dict[str, list[str]] = {}
    original = Figure.savefig

    def watch(self, fname, *a, **kw):
        # every figure is written through atomic_write: an open temporary ".NAME.XXXXXXXX.tmp"
        name = Path(os.readlink(f"/proc/self/fd/{fname.fileno()}")).name if hasattr(fname, "fileno") else str(fname)
        seen[name[1:].rsplit(".", 2)[0] if name.endswith(".tmp") else Path(name).name] = figure_problems(self)
        return original(self, fname, *a, **kw)

    mp = pytest.MonkeyPatch()
    mp.setattr(Figure, "savefig", watch)
    try:
        cfg = tmp / "tiny.toml"
        cfg.write_text(TINY)
        assert main(["reproduce", str(cfg), "--quick", "--quiet", "--out", str(tmp / "rep")]) == 0
        camp = tmp / "camp.toml"
        camp.write_text('[population]\ndistance = "log_uniform"\ndistance_max_tracks = 3000.0\ntemperature = "mixed"\n'
                        'gain_factor = [0.8, 1.2]\n[seek]\noff_track_window_tracks = 0.02\n')
        for est in ("vsme", "conventional"):
            f = tmp / f"{est}.toml"
            f.write_text(camp.read_text().replace("[population]\n", f'[population]\nestimator = "{est}"\n'))
            assert main(["campaign", str(f), "--seeks", "200", "--seed", "3", "--out", str(tmp / est),
                         "--workers", "1", "--quiet"]) == 0
        assert main(["compare", str(tmp / "vsme"), str(tmp / "conventional"), "--out", str(tmp / "cmp")]) == 0
        assert main(["design", "--plot", str(tmp / "loop.png")]) == 0
        assert main(["design", str(ROOT / "examples" / "nss.toml"), "--plot", str(tmp / "loop-notched.png")]) == 0
        assert main(["seek", "--distance", "8", "--plot", str(tmp / "seek.png")]) == 0
        frf = tmp / "frf.csv"
        f_hz = np.geomspace(10.0, 2e4, 800)
        s = 2j * np.pi * f_hz
        H = 1e4 * (1 / s**2 - 0.1 / (s**2 + 2 * 0.02 * (2 * np.pi * 4100) * s + (2 * np.pi * 4100) ** 2))
        H = H * np.exp(-2e-5 * s) / (0.0254 / 76200 / 0.0475)
        frf.write_text("frequency_hz,real,imag\n" + "".join(f"{float(a)!r},{float(b.real)!r},{float(b.imag)!r}\n"
                                                           for a, b in zip(f_hz, H, strict=True)))
        assert main(["fit", str(frf), "--plot", str(tmp / "fit.png")]) == 0
    finally:
        mp.undo()
    return seen


REPORT = ["fig04_open_loop", "fig05_sinusoid_500_position", "fig06_sinusoid_500_estimation",
          "fig07_sinusoid_5000_position", "fig07b_sinusoid_5000_estimation", "fig08_seek8_position",
          "fig09_seek8_estimation", "fig10_symptom", "fig11_random_conventional", "fig12_random_vsme",
          "random_offtrack_window", "random_settle_hist", "every_seek_decades", "ablation", "sensitivity_map",
          "sinusoid_reach", "robustness_matrix", "release_curve", "follow_population", "follow_spectrum",
          "follow_sensitivity", "follow_budget", "follow_gamma"]
PAGES = ["summary_offtrack_distance", "summary_settle_cdf", "summary_offtrack_conditions", "summary_failures",
         "summary_offtrack_matrix",
         "compare_bins", "compare_offtrack_distance", "compare_settle_cdf"]
COMMANDS = ["loop", "loop-notched", "seek", "fit"]


@pytest.mark.parametrize("name", REPORT + PAGES + COMMANDS)
def test_a_reader_can_read_the_figure(drawn, name):
    assert f"{name}.png" in drawn, sorted(drawn)
    assert drawn[f"{name}.png"] == [], drawn[f"{name}.png"]


def test_every_drawn_figure_was_judged(drawn):
    """No figure escapes the list above (a new one is judged too)."""
    assert set(drawn) == {f"{n}.png" for n in REPORT + PAGES + COMMANDS}


# ------------------------------------------------------------------ the judge can fail
def _fig(**kw):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(**kw)


def test_the_judge_finds_a_strip_small_text_a_legend_on_the_data_and_a_negative_probability():
    import matplotlib.pyplot as plt

    fig, ax = _fig(figsize=(15, 4))
    x = np.linspace(0, 1, 200)
    ax.plot(x, 0.5 + 0.0 * x, label="a curve")  # through the middle, where the legend is
    ax.legend(loc="center")
    ax.set_xlabel("x", fontsize=5)
    ax.set_ylabel("off-track probability")
    ax.set_ylim(-0.1, 1.1)
    got = " | ".join(figure_problems(fig))
    plt.close(fig)
    for want in ("larger than", "a strip", "at 5 pt", "covers", "a probability lies in [0, 1]"):
        assert want in got, got
    fig, ax = _fig(figsize=(8, 4))
    ax.plot(x, x)
    assert figure_problems(fig) == ["axes '': no x label", "axes '': no y label"]
    plt.close(fig)


def test_loop_phases_are_on_one_branch():
    """A loop with a double integrator (phase -180 at low frequency) and the same loop
    with an integrator more (-270): both in (-360, 0] at their crossover, whatever the
    wrapped angle, and continuous."""
    f = np.geomspace(1.0, 1e4, 2000)
    s = 2j * np.pi * f
    wc = 2 * np.pi * 1000.0
    for L in ((wc / s) ** 2 * (1 + s / (wc / 3)) / (1 + s / (3 * wc)) * np.exp(-2e-5 * s),
              (wc / s) ** 3 * (1 + s / (wc / 10)) * (1 + s / (wc / 3)) / (1 + s / (3 * wc)) ** 2):
        ph = loop_phase_deg(L)
        i = int(np.flatnonzero((np.abs(L[:-1]) >= 1) & (np.abs(L[1:]) < 1))[0])
        assert -360.0 < ph[i] <= 0.0 and np.max(np.abs(np.diff(ph))) < 10.0
        assert math.isclose(ph[i] % 360.0, np.degrees(np.angle(L[i])) % 360.0, abs_tol=1e-9)

