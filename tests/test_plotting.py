import subprocess
import sys

import numpy as np
import pytest

from sb3_gaits.cli import main
from sb3_gaits.plotting import hybrid_phases
from sb3_gaits.rewards import GAITS


def test_hybrid_phases_of_walk_and_run():
    phi = np.linspace(0, 1, 500, endpoint=False)
    walk = set(hybrid_phases(GAITS["walk"], phi))
    assert walk == {"double stance", "left stance", "right stance"}
    run = set(hybrid_phases(GAITS["run"], phi))
    assert run == {"flight", "left stance", "right stance"}


@pytest.mark.parametrize("gait", ["walk", "skip"])
def test_plot_gait_cli_writes_png(tmp_path, gait):
    out = tmp_path / f"{gait}.png"
    assert main(["plot-gait", gait, "-o", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert out.stat().st_size > 20_000


def test_a_path_without_a_suffix_gets_png_and_is_the_one_printed(tmp_path, capsys):
    assert main(["plot-gait", "hop", "-o", str(tmp_path / "out" / "hop")]) == 0
    written = tmp_path / "out" / "hop.png"
    assert capsys.readouterr().out.strip() == str(written)
    assert written.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_gait_unknown_name(tmp_path, capsys):
    assert main(["plot-gait", "moonwalk", "-o", str(tmp_path / "x.png")]) == 2
    assert "valid gaits are" in capsys.readouterr().err
    assert not (tmp_path / "x.png").exists()


def test_measured_force_is_drawn_beside_the_expected_coefficients():
    from sb3_gaits.plotting import plot_gait, plt

    centers = (np.arange(20) + 0.5) / 20
    profile = np.stack([np.linspace(0, 300, 20), np.linspace(300, 0, 20)], axis=1)
    profile[3, 1] = np.nan  # a bin no step fell in stays empty
    plain = plot_gait(GAITS["skip"])
    fig = plot_gait(GAITS["skip"], measured_force=(centers, profile), measured_title="agent X")
    assert len(fig.axes) == len(plain.axes) + 2
    measured = [ax for ax in fig.axes if ax.get_ylabel().endswith("GRF (N)")]
    assert [ax.get_ylabel() for ax in measured] == ["left foot GRF (N)", "right foot GRF (N)"]
    assert measured[0].get_title() == "agent X"
    for foot, ax in enumerate(measured):
        (bars,) = ax.containers
        heights = np.array([bar.get_height() for bar in bars])
        np.testing.assert_allclose(heights, profile[:, foot])
        # Both feet on one force scale, above the largest bin.
        assert ax.get_ylim() == pytest.approx((0, 330))
    plt.close(plain)
    plt.close(fig)


@pytest.mark.parametrize(
    ("measured", "message"),
    [
        ((np.linspace(0.1, 0.9, 5), np.zeros((5, 3))), r"profile of shape \(bins, 2\)"),
        ((np.linspace(0.1, 0.9, 5), np.zeros((4, 2))), r"got \(5,\) and \(4, 2\)"),
        ((np.linspace(0.5, 1.5, 5), np.zeros((5, 2))), r"in \[0, 1\]"),
        ((np.zeros(5),), "a pair"),
    ],
)
def test_a_malformed_force_profile_is_refused(measured, message):
    from sb3_gaits.plotting import plot_gait

    with pytest.raises(ValueError, match=message):
        plot_gait(GAITS["walk"], measured_force=measured)


def test_python_dash_m_runs_headless(tmp_path):
    out = tmp_path / "hop.png"
    subprocess.run(
        [sys.executable, "-m", "sb3_gaits", "plot-gait", "hop", "-o", str(out)],
        check=True,
        env={"PATH": "", "MPLBACKEND": ""},
        capture_output=True,
    )
    assert out.exists()


@pytest.mark.parametrize(
    ("with_forces", "with_speed"), [(False, False), (True, False), (True, True)]
)
def test_learning_curve_adds_the_load_and_speed_panels_when_logged(
    tmp_path, with_forces, with_speed
):
    import csv

    import matplotlib.image

    from sb3_gaits.plotting import save_learning_curve

    rows = []
    for i in range(1, 11):
        row = {"samples": 50_000 * i, "episode_reward_mean": 10.0 * i, "contact_agreement": 0.6}
        # Older rows of a resumed run lack the force columns: they stay empty.
        if with_forces and i > 4:
            row |= {"force_in_swing": 180.0 - 5 * i, "force_in_stance": 180.0 + 5 * i}
        if with_speed and i > 7:
            row |= {"forward_speed": 0.05 * i, "commanded_forward_speed": 0.45}
        rows.append(row)
    curve = tmp_path / "learning_curve.csv"
    with curve.open("w", newline="") as f:
        fields = ["samples", "episode_reward_mean", "contact_agreement"]
        fields += ["force_in_swing", "force_in_stance", "forward_speed", "commanded_forward_speed"]
        writer = csv.DictWriter(f, fieldnames=fields, restval="")
        writer.writeheader()
        writer.writerows(rows)
    height = matplotlib.image.imread(save_learning_curve(curve, tmp_path / "c.png")).shape[0]
    assert height == 352 * (1 + with_forces + with_speed)  # 3.2 in per panel at 110 dpi
