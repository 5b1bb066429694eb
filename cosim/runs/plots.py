"""Figures in the manner of the paper: sensed car park, potential and vector field, path (Figs.
1, 2, 4-6), simulated navigation and per-step control type, turning angle and acceleration
(Figs. 7-14), and the NN training loss curve."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402

from control import VehicleParams, VehicleState, footprint  # noqa: E402
from cosim.world.adapter import rectangles  # noqa: E402

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from cosim.runs.frames import RunResult
    from planner import Field, OccupancyGrid
    from sumo_net import LotGeometry

MODE_COLOURS = {"NN": "tab:blue", "blend": "tab:purple", "FC": "tab:orange"}
PARKED_COLOUR = "#3b4a63"  # parked cars: filled slate, apart from the moving users' lines
# How each kind of moving road user is drawn: the tracks' ``kind`` column (``car`` where the
# column is absent) picks the colour, the legend label and the body (length, width [m]) drawn at
# its last position. A new kind is one more entry here.
ROAD_USER_STYLES: dict[str, tuple[str, str, tuple[float, float]]] = {
    "car": ("tab:green", "moving cars (last position filled)", (4.5, 1.8)),
    "person": ("tab:purple", "people (last position filled)", (0.5, 0.5)),
}


def _legend_outside(
    ax: Axes, ncol: int = 4, fontsize: float = 8, background: str | None = None
) -> None:
    """The legend under the axes, below the x tick labels and label, so it never covers the lot.

    The gap is in font sizes (``borderaxespad``), not in axes fractions, so a flat lot's short
    axes leave the same room for the x label as a square one's. ``background`` fills the
    legend's box (for light lines, drawn over a dark field, that white paper would hide).
    """
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, 0.0), borderaxespad=6.0, ncol=ncol,
              fontsize=fontsize, frameon=background is not None,
              facecolor=background or "white", framealpha=1.0,
              labelcolor="white" if background else None)  # fmt: skip


def _lot(ax: Axes, geometry: LotGeometry, parked: np.ndarray, goal_bay: str | None = None) -> None:
    """Draw the lot outline, drivable area, bays and parked cars."""
    ax.add_collection(
        PolyCollection(
            [np.asarray(p) for p in geometry.drivable],
            facecolors="0.93",
            edgecolors="none",
            zorder=0,
        )
    )
    bays = [np.asarray(b.polygon) for b in geometry.bays]
    ax.add_collection(PolyCollection(bays, facecolors="none", edgecolors="0.55", lw=0.6, zorder=1))
    if goal_bay is not None:
        ax.add_collection(
            PolyCollection(
                [np.asarray(geometry.bay(goal_bay).polygon)],
                facecolors="palegreen",
                edgecolors="green",
                lw=1.2,
                zorder=1,
            )
        )
    if len(parked):
        ax.add_collection(
            PolyCollection(
                list(parked),
                facecolors=PARKED_COLOUR,
                edgecolors="k",
                lw=0.5,
                zorder=2,
                label="parked cars (at the start)",
            )
        )
    if geometry.obstacles:  # a free area's polygons, a lot's kerbed islands
        ax.add_collection(
            PolyCollection(
                [np.asarray(o) for o in geometry.obstacles],
                facecolors="0.45",
                edgecolors="k",
                hatch="//",
                lw=0.5,
                zorder=2,
            )
        )
    b = np.asarray(geometry.boundary)
    ax.plot(*np.vstack([b, b[:1]]).T, color="k", lw=1.5, zorder=3)
    xmin, ymin, xmax, ymax = geometry.bounds
    ax.set_xlim(xmin - 1, xmax + 1)
    ax.set_ylim(ymin - 1, ymax + 1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def _obstacles(ax: Axes, grid: OccupancyGrid) -> None:
    """Occupied (inflated) cells of ``grid`` in dark grey over whatever is drawn below."""
    ax.imshow(
        np.where(grid.occupied, 1.0, np.nan),
        origin="lower",
        extent=grid.extent,
        cmap="Greys",
        vmin=0,
        vmax=1.2,
        interpolation="nearest",
    )


def _display_potential(potential: np.ndarray, occupied: np.ndarray) -> np.ndarray:
    """Rank-normalised potential in [0, 1] for display (the raw values span many decades)."""
    shown = np.full(potential.shape, np.nan)
    free = ~occupied
    vals = potential[free]
    if vals.size:
        order = np.argsort(np.argsort(vals, kind="stable"), kind="stable")
        shown[free] = order / max(len(vals) - 1, 1)
    return shown


def plan_figures(
    out: Path,
    *,
    geometry: LotGeometry,
    parked: np.ndarray,
    grid: OccupancyGrid,
    field: Field,
    path: np.ndarray,
    marks: np.ndarray,
    field_path: np.ndarray,
    start: tuple[float, float],
    goal: tuple[float, float],
    goal_bay: str | None,
) -> list[Path]:
    """The paper's Figs. 4 (sensed car park), 5 (potential field), 2 (vector field), 6 (path)."""
    out.mkdir(parents=True, exist_ok=True)
    return [
        _sensed_figure(out, geometry, parked, start, goal, goal_bay),
        _potential_figure(out, grid, field, path, marks, field_path, goal),
        _vector_figure(out, grid, field, goal),
        _path_figure(out, geometry, parked, path, marks, field_path, start, goal, goal_bay),
    ]


def _sensed_figure(
    out: Path,
    geometry: LotGeometry,
    parked: np.ndarray,
    start: tuple[float, float],
    goal: tuple[float, float],
    goal_bay: str | None,
) -> Path:
    """Fig. 4: the sensed car park with start and goal."""
    fig, ax = plt.subplots(figsize=(10, 6.5))
    _lot(ax, geometry, parked, goal_bay)
    ax.plot(*start, "o", color="tab:red", ms=9, label="start S")
    ax.plot(*goal, "*", color="green", ms=14, label="goal G")
    ax.set_title("Sensed car park: bays, parked cars, start and goal (cf. paper Fig. 4)")
    _legend_outside(ax)
    return _save(fig, out / "sensed_car_park.png")


def _potential_figure(
    out: Path,
    grid: OccupancyGrid,
    field: Field,
    path: np.ndarray,
    marks: np.ndarray,
    field_path: np.ndarray,
    goal: tuple[float, float],
) -> Path:
    """Figs. 1, 5: the potential (rank-normalised) with the path and its marks."""
    fig, ax = plt.subplots(figsize=(10, 6.5))
    shown = _display_potential(field.potential, grid.occupied)
    im = ax.imshow(
        shown, origin="lower", extent=grid.extent, cmap="viridis", interpolation="nearest"
    )
    _obstacles(ax, grid)
    ax.plot(field_path[:, 0], field_path[:, 1], ":", color="w", lw=1.5, label="steepest descent")
    ax.plot(path[:, 0], path[:, 1], color="w", lw=2, label="path")
    ax.plot(marks[:, 0], marks[:, 1], "o", color="tab:red", ms=3.5, label="orientation marks")
    ax.plot(*goal, "*", color="yellow", ms=14)
    fig.colorbar(im, ax=ax, shrink=0.7, label="potential U, rank-normalised (0 goal … 1 highest)")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(
        f"Harmonic potential field ({field.method}, {grid.shape[1]}×{grid.shape[0]} cells, "
        f"{field.seconds:.2f} s) with path and marks (cf. Figs. 1, 5)"
    )
    _legend_outside(ax, background="0.35")
    return _save(fig, out / "potential_field.png")


def _vector_figure(out: Path, grid: OccupancyGrid, field: Field, goal: tuple[float, float]) -> Path:
    """Fig. 2: directions of the vector field F = -grad U."""
    fig, ax = plt.subplots(figsize=(10, 6.5))
    fx, fy = field.vector_field()
    ny, nx = fx.shape
    step = max(1, int(round(max(nx, ny) / 70)))
    jj, ii = np.mgrid[0:ny:step, 0:nx:step]
    x0, x1, y0, y1 = grid.extent
    xs = x0 + (ii + 0.5) * (x1 - x0) / nx
    ys = y0 + (jj + 0.5) * (y1 - y0) / ny
    u, v = fx[jj, ii], fy[jj, ii]
    norm = np.hypot(u, v)
    ok = (norm > 0) & ~grid.occupied[jj, ii]
    _obstacles(ax, grid)
    ax.quiver(
        xs[ok],
        ys[ok],
        (u / np.where(norm > 0, norm, 1))[ok],
        (v / np.where(norm > 0, norm, 1))[ok],
        color="tab:blue",
        scale=80,
        width=0.0015,
    )
    ax.plot(*goal, "*", color="green", ms=14)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("Vector field F = -grad U, directions (cf. Fig. 2); black: inflated obstacles")
    return _save(fig, out / "vector_field.png")


def _path_figure(
    out: Path,
    geometry: LotGeometry,
    parked: np.ndarray,
    path: np.ndarray,
    marks: np.ndarray,
    field_path: np.ndarray,
    start: tuple[float, float],
    goal: tuple[float, float],
    goal_bay: str | None,
) -> Path:
    """Fig. 6: the computed path and its orientation marks in the lot."""
    fig, ax = plt.subplots(figsize=(10, 6.5))
    _lot(ax, geometry, parked, goal_bay)
    ax.plot(
        field_path[:, 0],
        field_path[:, 1],
        ":",
        color="tab:blue",
        lw=1.2,
        label="field's steepest descent",
    )
    ax.plot(path[:, 0], path[:, 1], color="tab:blue", lw=2, label="path (centred, bay entry)")
    ax.quiver(
        marks[:, 0],
        marks[:, 1],
        np.cos(marks[:, 2]),
        np.sin(marks[:, 2]),
        color="tab:red",
        scale=40,
        width=0.003,
        label="orientation marks",
    )
    ax.plot(*start, "o", color="tab:red", ms=9, label="S")
    ax.plot(*goal, "*", color="green", ms=14, label="G")
    ax.set_title(f"Computed path from S to G, {len(marks)} orientation marks (cf. Fig. 6)")
    _legend_outside(ax)
    return _save(fig, out / "path.png")


def run_figures(
    result: RunResult, out: Path, geometry: LotGeometry, goal_bay: str | None
) -> list[Path]:
    """Simulated navigation (Figs. 7/11) and control type / turning angle / acceleration."""
    out.mkdir(parents=True, exist_ok=True)
    return [
        _navigation_figure(result, out, geometry, goal_bay),
        _controls_figure(result, out),
    ]


def _navigation_figure(
    result: RunResult, out: Path, geometry: LotGeometry, goal_bay: str | None
) -> Path:
    """Figs. 7, 11: the ego's track coloured by control type, the other cars' tracks."""
    steps = result.steps
    tracks = result.tracks
    first = tracks[(tracks["step"] == tracks["step"].min()) & tracks["parked"]]
    parked = _rects_from_tracks(first)

    fig, (ax, zoom) = plt.subplots(1, 2, figsize=(16, 7), gridspec_kw={"width_ratios": [3, 1.3]})
    _lot(ax, geometry, parked, goal_bay)
    ax.plot(result.path[:, 0], result.path[:, 1], "--", color="0.4", lw=1.2, label="planned path")
    ax.plot(result.marks[:, 0], result.marks[:, 1], "o", color="0.4", ms=2.5)
    _road_users(ax, tracks)
    pts = steps[["x", "y"]].to_numpy()
    segs = np.stack([pts[:-1], pts[1:]], axis=1)
    colours = [MODE_COLOURS.get(m, "k") for m in steps["mode"].astype(str).to_numpy()[:-1]]
    ax.add_collection(LineCollection(list(segs), colors=colours, lw=2.8, zorder=4))
    for mode, colour in MODE_COLOURS.items():
        ax.plot([], [], color=colour, lw=3, label=f"ego: {mode}")
    _gear_marks(ax, steps, result.summary)
    _goal_zoom(zoom, steps, result, geometry, parked, goal_bay)
    s = result.summary
    ax.set_title(
        f"{s['scenario']} — policy {s['policy']}, seed {s['seed']}: {s['outcome']}, "
        f"{s['switches']} switches, min clearance {s['min_clearance_m']:.2f} m to cars, "
        f"{s.get('min_boundary_clearance_m', math.nan):.2f} m to walls (cf. Figs. 7, 11)"
    )
    _legend_outside(ax, ncol=5)
    return _save(fig, out / "navigation.png")


def _road_users(ax: Axes, tracks: pd.DataFrame, *, legend: bool = True) -> None:
    """Every moving road user's track, and its body filled at its last position, in the style
    of its kind (``ROAD_USER_STYLES``); parked cars are the lot's (``_lot``)."""
    moving = tracks[~tracks["parked"]]
    kinds = moving["kind"] if "kind" in moving else np.full(len(moving), "car")
    for kind, users in moving.groupby(np.asarray(kinds), sort=True):
        colour, label, (length, width) = ROAD_USER_STYLES.get(
            str(kind), ("tab:brown", str(kind), (0.5, 0.5))
        )
        for _vid, g in users.groupby("id", sort=True):
            ax.plot(g["x"], g["y"], color=colour, lw=1.5, alpha=0.8, zorder=3)
        last = users.groupby("id", sort=True).tail(1)
        bodies = rectangles(
            last[["x", "y"]].to_numpy(), last["psi"].to_numpy(),
            np.full(len(last), length), np.full(len(last), width),
        )  # fmt: skip
        ax.add_collection(
            PolyCollection(
                list(bodies),
                facecolors=colour,
                edgecolors="k",
                lw=0.6,
                alpha=0.85,
                zorder=3,
                label=label if legend else None,
            )  # fmt: skip
        )


def _ego_rectangle(x: float, y: float, psi: float, summary: dict[str, Any]) -> np.ndarray:
    """(4, 2) the ego's body at one step's rear-axle pose (the run's vehicle, else the default)."""
    return footprint(
        VehicleState(x, y, psi, 0.0, 0.0), VehicleParams(**summary.get("vehicle_m", {}))
    )


def _gear_marks(ax: Axes, steps: pd.DataFrame, summary: dict[str, Any]) -> None:
    """Reverse stretches as a white dashed line over the track, cusps as black crosses, and
    the ego's final rectangle."""
    if "gear" in steps:
        gear = steps["gear"].to_numpy()
        back = np.where(gear < 0, steps["y"].to_numpy(), np.nan)
        ax.plot(steps["x"], back, color="white", lw=1.2, ls=(0, (2, 2)), zorder=5)
        ax.plot([], [], color="0.3", lw=1.2, ls=(0, (2, 2)), label="reverse")
        cusp = np.flatnonzero(np.diff(gear) != 0) + 1
        if len(cusp):
            ax.plot(steps["x"].iloc[cusp], steps["y"].iloc[cusp], "x", color="k", ms=7, mew=2,
                    zorder=6, label=f"cusps ({len(cusp)})")  # fmt: skip
    for goal in summary.get("goal_poses") or []:  # the poses the run may end at
        g = _ego_rectangle(goal[0], goal[1], goal[2], summary)
        ax.fill(g[:, 0], g[:, 1], facecolor="none", edgecolor="green", lw=1.0, ls="--", zorder=5)
    last = steps.iloc[-1]
    body = _ego_rectangle(float(last["x"]), float(last["y"]), float(last["psi"]), summary)
    ax.fill(body[:, 0], body[:, 1], facecolor="none", edgecolor="tab:red", lw=1.8, zorder=6,
            label="ego at the end")  # fmt: skip


TRAIL_STEP = 1.0  # [m] of driving between two of the ego's rectangles drawn in the zoom


def _body_trail(ax: Axes, steps: pd.DataFrame, summary: dict[str, Any]) -> None:
    """The ego's rectangle every ``TRAIL_STEP`` of driving (blue forward, red in reverse)."""
    x, y, psi = (steps[c].to_numpy(dtype=float) for c in ("x", "y", "psi"))
    gear = steps["gear"].to_numpy() if "gear" in steps else np.ones(len(x))
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    marks = np.searchsorted(s, np.arange(0.0, s[-1], TRAIL_STEP))
    for k in np.unique(marks):
        body = _ego_rectangle(x[k], y[k], psi[k], summary)
        colour = "tab:red" if gear[k] < 0 else "tab:blue"
        ax.fill(body[:, 0], body[:, 1], facecolor="none", edgecolor=colour, lw=0.4, alpha=0.6,
                zorder=4)  # fmt: skip


def _goal_zoom(
    ax: Axes,
    steps: pd.DataFrame,
    result: RunResult,
    geometry: LotGeometry,
    parked: np.ndarray,
    goal_bay: str | None,
) -> None:
    """A zoom on the ego's final pose: the manoeuvre, its gears, the body at the end."""
    end = steps[["x", "y"]].to_numpy()[-1]
    _lot(ax, geometry, parked, goal_bay)
    _road_users(ax, result.tracks, legend=False)
    ax.plot(result.path[:, 0], result.path[:, 1], "--", color="0.4", lw=1.0)
    colours = [MODE_COLOURS.get(m, "k") for m in steps["mode"].astype(str).to_numpy()[:-1]]
    pts = steps[["x", "y"]].to_numpy()
    ax.add_collection(
        LineCollection(list(np.stack([pts[:-1], pts[1:]], 1)), colors=colours, lw=2.4, zorder=4)
    )
    _body_trail(ax, steps, result.summary)
    _gear_marks(ax, steps, result.summary)
    ax.set_xlim(end[0] - 10, end[0] + 10)
    ax.set_ylim(end[1] - 10, end[1] + 10)
    ax.set_title("the last metres (rear axle; white dashes: reverse)", fontsize=9)


def _controls_figure(result: RunResult, out: Path) -> Path:
    """Figs. 8-10, 12-14: control type, turning angle and acceleration per sampling step."""
    steps, s = result.steps, result.summary
    fig, axes = plt.subplots(3, 1, figsize=(11, 7.5), sharex=True)
    k = steps["step"].to_numpy()
    fc = steps["blend"].to_numpy()
    axes[0].step(k, fc, where="post", color="tab:orange")
    axes[0].set_yticks([0, 1], ["NN", "FC"])
    axes[0].set_ylabel("control type")
    conflict = steps["conflict"].to_numpy().astype(bool)
    if conflict.any():
        axes[0].fill_between(
            k,
            0,
            1,
            where=conflict,
            color="tab:red",
            alpha=0.15,
            step="post",
            label="moving obstacle\non the path",
        )
        axes[0].legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, frameon=False)
    axes[1].plot(k, steps["steer"], color="tab:blue")
    axes[1].set_ylabel("turning angle [rad]")
    axes[2].plot(k, steps["accel"], color="tab:blue")
    axes[2].set_ylabel("acceleration [m/s²]")
    axes[2].set_xlabel("sampling step")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].set_title(
        f"{s['scenario']} ({s['policy']}): control type, turning angle, acceleration "
        "(cf. Figs. 8-10, 12-14)"
    )
    return _save(fig, out / "controls.png")


def loss_curve(losses: list[float], out: Path, title: str = "NN tracker training") -> Path:
    """The training loss per epoch, log scale."""
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.semilogy(np.arange(1, len(losses) + 1), losses, marker="o", ms=3)
    ax.set_xlabel("epoch")
    ax.set_ylabel("loss")
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    return _save(fig, out)


def _rects_from_tracks(rows: pd.DataFrame) -> np.ndarray:

    if len(rows) == 0:
        return np.zeros((0, 4, 2))
    centres = rows[["x", "y"]].to_numpy()
    n = len(rows)
    return rectangles(centres, rows["psi"].to_numpy(), np.full(n, 4.5), np.full(n, 1.8))


def _save(fig: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")  # keeps the legends outside the axes
    plt.close(fig)
    return path
