"""The report's caption numbers (granpipe.report) on datasets with known values,
the page that shows a clip, and the include that puts the numbers in a caption."""

import base64
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from jinja2 import Environment

from granpipe import report
from granpipe.workflow import FIGURES
from test_answer import states  # noqa: F401 (the synthetic state table, a fixture)

REPO = Path(__file__).resolve().parents[1]


def fit_dataset():
    """Fig. 3's fit dataset, as fit_phase writes it, with chosen numbers."""
    shape = (1, 1, 1, 2)
    values = {"phase_fit_intercept": [0.912, 0.405], "phase_fit_slope": [-0.0041, -0.0062],
              "phase_fit_intercept_stderr": [0.0031, 0.0022], "phase_fit_slope_stderr": [0.00013, 0.00009],
              "phase_fit_Gamma_min": [16.0, 16.5], "phase_fit_Gamma_max": [35.0, 34.5],
              "phase_fit_points": [39, 37]}
    return xr.Dataset({name: (("phi", "N", "f", "wall"), np.reshape(v, shape)) for name, v in values.items()},
                      coords={"phi": [0.5], "N": [5], "f": [50.0], "wall": ["left", "right"]})


def test_fig3_caption_states_each_wall_s_fit_with_its_errors():
    text = report.fig3_numbers(fit_dataset())
    assert "left wall: theta_c = (0.912 +- 0.0031) + (-0.0041 +- 0.00013) Gamma, from 39 locked" in text
    assert "right wall: theta_c = (0.405 +- 0.0022) + (-0.0062 +- 9e-05) Gamma, from 37" in text
    assert "Gamma in [16.5, 34.5]" in text


def test_fig9_caption_quotes_the_answer_of_the_state_table(states):  # noqa: F811
    text = report.fig9_numbers(states)
    # test_answer's table: the up sweep holds n = 2 to Gamma 20 and then 3; the down sweep 3 to 18
    assert "N = 3: up sweep II (16-20), III (22-22); down sweep III (22-18), II (16-16)" in text
    assert "minority state at Gamma 18 (n = 3, 25 %)" in text
    assert "mode I found at Gamma 16 (by replicas: none)" in text   # by a seed only
    assert "8 starts a point" in text


def test_fig5_caption_states_the_master_equation_s_agreement(states):  # noqa: F811
    ratio = np.array([[1.0, np.nan], [1.02, 0.94], [np.nan, 0.99]])   # (Gamma, N)
    sweep = xr.Dataset({"E_t_over_nE1": (("Gamma", "N"), ratio)},
                       coords={"Gamma": [16.0, 18.0, 20.0], "N": [2, 5]})
    text = report.fig5_numbers(sweep, states)
    assert "N = 2: E_t / (n E_1) = 1.01 on average over 2, from 1 to 1.02; 100 % within 3 % of 1" in text
    assert "N = 5: E_t / (n E_1) = 0.965 on average over 2, from 0.94 to 0.99; 50 % within 3 % of 1" in text
    assert "state-points" in text and "100 % within 3 % of 1" in text.splitlines()[-1]


def test_phase_diagram_caption_counts_points_modes_and_coexistence(states):  # noqa: F811
    text = report.phase_diagram_numbers(states, "phi")
    assert "phi = 0.5: 4 points; n found: I, II, III; two or more states at 3 points" in text


def test_every_figure_has_numbers_a_caption_text_a_script_and_a_module():
    """What goes by a figure's name (granpipe.workflow.figures)."""
    assert set(report.FIGURE_NUMBERS) == set(FIGURES)
    for figure in FIGURES:
        for path in (f"workflow/report/{figure}.rst", f"workflow/scripts/{figure}.py",
                     f"src/granpipe/figures/{figure}.py"):
            assert (REPO / path).is_file(), path
    caption = (REPO / "workflow" / "report" / "figure.rst").read_text()
    assert ".. include:: workflow/report/{{ snakemake.wildcards.figure }}.rst" in caption
    assert ".. include:: {{ snakemake.input.caption }}" in caption


def test_a_figure_s_text_and_numbers_land_in_the_rendered_caption(tmp_path, monkeypatch):
    """What Snakemake does with the figures' one caption (snakemake.report): Jinja2, then
    docutils from the project folder, where the includes find the figure's text and fragment."""
    from docutils.core import publish_parts

    shutil.copytree(REPO / "workflow" / "report", tmp_path / "workflow" / "report")
    monkeypatch.chdir(tmp_path)
    report.write_text("results/captions/fig3_phase.rst", report.fig3_numbers(fit_dataset()))

    class Snakemake:
        input = {"caption": "results/captions/fig3_phase.rst"}
        wildcards = {"figure": "fig3_phase"}

    caption = (REPO / "workflow" / "report" / "figure.rst").read_text()
    rendered = Environment(trim_blocks=True, lstrip_blocks=True).from_string(caption).render(snakemake=Snakemake)
    body = publish_parts(rendered, writer="html")["body"]
    assert "(0.912 +- 0.0031)" in body and "System Message" not in body
    assert "Fig. 3" in body and "Fig. 2" not in body


def test_a_clip_page_embeds_its_gif_byte_for_byte(tmp_path):
    from PIL import Image

    gif = tmp_path / "clip.gif"
    frames = [Image.new("RGB", (4, 2), color) for color in ("red", "blue")]
    frames[0].save(gif, save_all=True, append_images=frames[1:], duration=100)
    page = report.clip_page(gif, "Gamma = 20 <state>", "n = 2 & more")
    (data,) = re.findall(r'src="data:image/gif;base64,([^"]+)"', page)
    assert base64.b64decode(data) == gif.read_bytes()
    assert "Gamma = 20 &lt;state&gt;" in page and "n = 2 &amp; more" in page


def test_text_is_written_whole_or_not_at_all(tmp_path, monkeypatch):
    path = tmp_path / "captions" / "x.rst"
    report.write_text(path, "first")

    def broken(self, *args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(Path, "write_text", broken)
    with pytest.raises(OSError):
        report.write_text(path, "second")
    assert path.read_text() == "first"
    assert sorted(p.name for p in path.parent.iterdir()) == ["x.rst"]


def test_numbers_say_n_a_rather_than_nan():
    assert report.number(float("nan")) == "n/a" and report.number(None) == "n/a"
    assert report.number(0.0123456, 3) == "0.0123"


def test_the_switch_caption_states_the_switch_and_how_the_replay_matches():
    choice = {"run": "results/runs/a.nc", "summary": "s.nc", "period": 560, "from_state": "n = 2 (PRM)",
              "to_state": "n = 3 (CRM)", "kind": "switch"}
    same = {"first_differing_period": None, "identical_before": 1000, "clip_energy_max_relative_deviation": 0.0,
            "clip_impact_counts_equal": True}
    text = report.switch_clip_numbers(choice, same, (558.0, 563.0))
    assert "n = 2 (PRM) -> n = 3 (CRM) at period 560 of ``results/runs/a.nc``" in text
    assert "periods 558 to 563" in text and "bit-identical to the original in every per-period variable:" in text
    assert "before period" not in text and "bug" not in text
    comparison = {"first_differing_period": 558, "identical_before": 558,
                  "clip_energy_max_relative_deviation": 3.2e-9, "clip_impact_counts_equal": True}
    drifted = report.switch_clip_numbers(choice, comparison, (558.0, 563.0))
    assert "before period 558" in drifted and "3.2e-09" in drifted and "a bug to report" in drifted
    quiet = report.switch_clip_numbers({**choice, "kind": "no switch", "to_state": "n = 2 (PRM)"},
                                       {**comparison, "clip_impact_counts_equal": False}, (558.0, 563.0))
    assert "no run of the study switches" in quiet and "n = 2 (PRM) from period 560" in quiet
    assert "impact counts that differ" in quiet
