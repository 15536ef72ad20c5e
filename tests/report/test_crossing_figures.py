"""The report's crossing: a still at the peak head acceleration and an animated GIF, per shape."""

import numpy as np
import pytest
from PIL import Image

from humps_sim.apps.report import crossing, figures
from humps_sim.core import scene
from humps_sim.core.params import HumpDesign, RunOptions

STUDY = {"settings": {"baseline_length_m": 3.5, "height_m": 0.1, "ramp_ratio": 0.2},
         "relative_maximum": {"half_sine": {"az_relative_maximum_kmh": 22.0}}}


@pytest.fixture(scope="module")
def drawn(tmp_path_factory):
    import matplotlib.pyplot as plt

    out = tmp_path_factory.mktemp("crossing")
    model = figures.Model(options=RunOptions(duration_s=4.0))
    with plt.rc_context(figures.STYLE):
        return crossing.crossing_figures(STUDY, model, out, "half_sine"), model


def test_a_still_at_the_peak_and_a_gif_of_the_crossing(drawn):
    (still, gif), model = drawn
    assert still.name == "crossing_peak_half_sine.png" and gif.name == "crossing_half_sine.gif"
    c = scene.crossing_of_run(HumpDesign("half_sine", 3.5), 22 / 3.6, model.vehicle,
                              model.driver, model.options)
    peak = int(np.argmax(np.abs(c.head_vertical_acceleration_mps2)))
    assert f"at t = {peak * c.sample_period_s:.3f} s" in still.caption
    with Image.open(still.path) as image:
        assert image.format == "PNG" and 850 <= image.size[0] <= 1050
    end = scene.crossing_end_s(c, crossing.SETTLE_S)
    with Image.open(gif.path) as image:
        assert image.format == "GIF"
        # 20 frames per simulated second from t = 0 to the end, played in real time.
        assert image.n_frames == len(scene.frame_samples(c, crossing.GIF_FPS, end_s=end))
        assert image.info["duration"] == 50 and image.info.get("loop") == 0
        assert 400 <= image.size[0] <= 500
        # The frames differ: the car moves.
        image.seek(0)
        first = np.asarray(image.convert("RGB"))
        image.seek(image.n_frames // 2)
        middle = np.asarray(image.convert("RGB"))
        assert np.mean(first != middle) > 0.01
    assert gif.path.stat().st_size < 1_500_000


def test_the_report_page_shows_them(drawn, tmp_path):
    from humps_sim.apps.report import page

    (still, gif), _ = drawn
    blocks = [("fig", still), ("fig", gif)]
    text = page.render_markdown(blocks, "figures")
    assert "![The crossing at the peak head acceleration: half-sine](figures/" \
           "crossing_peak_half_sine.png)" in text
    assert "(figures/crossing_half_sine.gif)" in text
