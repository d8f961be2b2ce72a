"""Figures: of a gait specification, the paper's Fig. 3 (polar phase intervals) and Fig. 4
(expected phase coefficients of each foot over the cycle, hybrid phases shaded), optionally
with an agent's measured force profile beside them; of a training run, its learning curve.
Headless."""

from __future__ import annotations

import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # figures are written to files; never needs a display

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from sb3_gaits.rewards.gait import FOOT_NAMES, GaitSpec  # noqa: E402

#: Hybrid phases: what the two feet do together, from the hard schedule.
HYBRID_COLORS = {
    "double stance": "#b8d8b8",
    "left stance": "#cfe0f5",
    "right stance": "#f5e0cf",
    "flight": "#e8e8e8",
}
PHASE_COLORS = {"swing": "#d9534f", "stance": "#3b7dd8"}


def hybrid_phases(spec: GaitSpec, phi: np.ndarray) -> np.ndarray:
    """Label of the combined contact state at each cycle time (keys of ``HYBRID_COLORS``)."""
    stance = spec.expected_stance(phi)
    labels = np.full(phi.shape, "flight", dtype=object)
    labels[stance[:, 0] & ~stance[:, 1]] = "left stance"
    labels[~stance[:, 0] & stance[:, 1]] = "right stance"
    labels[stance[:, 0] & stance[:, 1]] = "double stance"
    return labels


def _shade_hybrid(ax, spec: GaitSpec, phi: np.ndarray) -> None:
    labels = hybrid_phases(spec, phi)
    edges = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    bounds = [0, *edges.tolist(), len(phi)]
    for lo, hi in zip(bounds[:-1], bounds[1:], strict=True):
        ax.axvspan(
            phi[lo], phi[min(hi, len(phi) - 1)], color=HYBRID_COLORS[labels[lo]], lw=0, zorder=0
        )


def plot_gait(
    spec: GaitSpec,
    n_points: int = 1000,
    measured_force: tuple[np.ndarray, np.ndarray] | None = None,
    measured_title: str = "measured",
) -> Figure:
    """Draw the polar phase plot (Fig. 3) and the expected coefficients (Fig. 4) of ``spec``,
    and, given an agent's measured force profile, that profile beside them on the same cycle
    axis and hybrid-phase shading.

    :param spec: the gait.
    :param n_points: samples per cycle.
    :param measured_force: ``(centers, profile)`` as
        :func:`sb3_gaits.evaluation.mean_force_profile` returns them: bin centers on the cycle
        (in [0, 1]) and each foot's mean contact-force norm in N, shape ``(bins, 2)``.
    :param measured_title: the title of the measured panels (say whose and at which speeds).
    :raises ValueError: when ``measured_force`` does not have that shape.
    """
    if measured_force is not None:
        _check_force_profile(measured_force)
    phi = np.linspace(0.0, 1.0, n_points)
    coef = spec.expected_coefficients(phi)
    columns = [1, 2.2] if measured_force is None else [1, 2.2, 2.2]
    fig = plt.figure(figsize=(11 if measured_force is None else 16, 4.8), layout="constrained")
    grid = fig.add_gridspec(2, len(columns), width_ratios=columns)

    polar = fig.add_subplot(grid[:, 0], projection="polar")
    polar.set_theta_zero_location("N")
    polar.set_theta_direction(-1)
    for ring, (foot, seq, theta) in enumerate(
        zip(FOOT_NAMES, spec.phases, spec.offsets, strict=True)
    ):
        for p in seq:
            # A phase at local time [start, end) happens at global phi = local - theta.
            start = 2 * np.pi * (p.start - theta)
            polar.bar(
                start,
                0.8,
                width=2 * np.pi * p.length,
                bottom=1 + ring,
                align="edge",
                color=PHASE_COLORS["swing" if p.is_swing else "stance"],
                edgecolor="white",
                alpha=0.85,
            )
        polar.text(np.pi / 2, 1.4 + ring, foot, ha="center", va="center", fontsize=8)
    polar.set_ylim(0, 3)
    polar.set_yticks([])
    polar.set_xticks(2 * np.pi * np.arange(4) / 4, ["0", "0.25", "0.5", "0.75"])
    polar.set_title(f"{spec.name}: phase intervals (cycle time)", fontsize=10)
    for name, color in PHASE_COLORS.items():
        polar.bar(0, 0, color=color, label=name)
    polar.legend(loc="lower center", bbox_to_anchor=(0.5, -0.18), ncol=2, fontsize=8)

    for foot, name in enumerate(FOOT_NAMES):
        ax = fig.add_subplot(grid[foot, 1])
        _shade_hybrid(ax, spec, phi)
        ax.plot(phi, coef[:, foot, 0], color=PHASE_COLORS["swing"], label=r"E[$C_{frc}$]")
        ax.plot(phi, coef[:, foot, 1], color=PHASE_COLORS["stance"], ls="--", label=r"E[$C_{spd}$]")
        ax.set_xlim(0, 1)
        ax.set_ylim(-1.1, 0.1)
        ax.set_ylabel(f"{name} foot")
        if foot == 0:
            ax.set_title(
                f"expected phase coefficients, kappa={spec.kappa:g}, period {spec.period:g} s",
                fontsize=10,
            )
            ax.legend(loc="lower right", fontsize=8)
        else:
            ax.set_xlabel(r"cycle time $\phi$")
            handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in HYBRID_COLORS.values()]
            ax.legend(handles, list(HYBRID_COLORS), loc="lower right", fontsize=7, ncol=4)
    if measured_force is not None:
        _plot_measured_force(fig, grid, spec, phi, measured_force, measured_title)
    return fig


def _check_force_profile(measured_force) -> None:
    try:
        centers, profile = (np.asarray(a, dtype=float) for a in measured_force)
    except (TypeError, ValueError):
        raise ValueError("measured_force must be a pair (centers, profile)") from None
    if centers.ndim != 1 or profile.shape != (len(centers), 2) or len(centers) == 0:
        raise ValueError(
            f"measured_force must be bin centers of shape (bins,) and a profile of shape "
            f"(bins, 2), one column per foot; got {centers.shape} and {profile.shape}"
        )
    if np.any((centers < 0) | (centers > 1)):
        raise ValueError("measured_force's bin centers must lie on the cycle, in [0, 1]")


def _plot_measured_force(fig, grid, spec: GaitSpec, phi, measured_force, title: str) -> None:
    """The third column of :func:`plot_gait`: each foot's measured mean GRF over the cycle, on
    the hybrid phases of the commanded schedule, so that force in a swing shows at a glance."""
    centers, profile = (np.asarray(a, dtype=float) for a in measured_force)
    # One force scale for both feet, so that the left-right comparison is honest.
    top = 1.1 * float(np.nanmax(profile)) if np.any(np.isfinite(profile)) else 1.0
    for foot, name in enumerate(FOOT_NAMES):
        ax = fig.add_subplot(grid[foot, 2])
        _shade_hybrid(ax, spec, phi)
        ax.bar(centers, profile[:, foot], width=1 / len(centers), color="#4a4a4a", alpha=0.75)
        ax.set_xlim(0, 1)
        ax.set_ylim(0, max(top, 1.0))
        ax.set_ylabel(f"{name} foot GRF (N)")
        if foot == 0:
            ax.set_title(title, fontsize=10)
        else:
            ax.set_xlabel(r"cycle time $\phi$")


def save_figure(fig, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` (format from the suffix; ``.png`` added when there is none),
    close it, and return the path written."""
    path = Path(path)
    if not path.suffix:
        path = path.with_suffix(".png")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def save_gait_figure(spec: GaitSpec, path: str | Path, **plot_kwargs) -> Path:
    """Render :func:`plot_gait` (``plot_kwargs`` go to it) to ``path`` and return the path
    written (see :func:`save_figure`)."""
    return save_figure(plot_gait(spec, **plot_kwargs), path)


def save_learning_curve(curve_csv: Path, path: Path) -> Path:
    """Samples against mean episode reward and contact agreement, from a snapshot's CSV."""
    with curve_csv.open(newline="") as f:
        rows = list(csv.DictReader(f))

    def series(key: str) -> tuple[np.ndarray, np.ndarray]:
        pairs = [(float(r["samples"]), float(r[key])) for r in rows if r.get(key)]
        return tuple(np.array(x) for x in zip(*pairs, strict=True)) if pairs else ([], [])

    # The weight shift that precedes stepping and the forward speed, where the run logged
    # them (older rows lack them): one panel each.
    swing, stance = series("force_in_swing"), series("force_in_stance")
    speed, commanded = series("forward_speed"), series("commanded_forward_speed")
    panels = 1 + bool(len(swing[0])) + bool(len(speed[0]))
    fig, axes = plt.subplots(
        panels, 1, figsize=(7, 3.2 * panels), sharex=True, layout="constrained"
    )
    axes = list(np.atleast_1d(axes))
    ax = axes.pop(0)
    x, y = series("episode_reward_mean")
    ax.plot(np.asarray(x) / 1e6, y, color="#2c6fbb", label="mean episode reward")
    ax.set_ylabel("mean episode reward", color="#2c6fbb")
    twin = ax.twinx()
    x, y = series("contact_agreement")
    twin.plot(np.asarray(x) / 1e6, y, color="#d9534f", label="contact agreement")
    twin.set_ylim(0.0, 1.0)
    twin.set_ylabel("contact agreement", color="#d9534f")
    if len(swing[0]):
        ax = axes.pop(0)
        ax.plot(swing[0] / 1e6, swing[1], color="#e08a1e", label="commanded swing")
        ax.plot(stance[0] / 1e6, stance[1], color="#555555", label="commanded stance")
        ax.set_ylabel("mean foot force (N)")
        ax.legend(loc="best", fontsize=8)
    if len(speed[0]):
        ax = axes.pop(0)
        ax.plot(speed[0] / 1e6, speed[1], color="#2a9d4b", label="pelvis vx")
        ax.plot(commanded[0] / 1e6, commanded[1], color="#555555", ls="--", label="commanded vx")
        ax.set_ylabel("mean forward speed (m/s)")
        ax.legend(loc="best", fontsize=8)
    ax.set_xlabel("samples (millions)")
    return save_figure(fig, path)
