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
