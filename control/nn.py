"""Neural-network tracker: features of the car relative to the orientation marks, a small MLP.

The MLP (trained in :mod:`control.train` with torch, by back-propagation) maps :data:`FEATURE_NAMES`
to the normalised turning angle ``steer / max_steer`` and acceleration ``accel / accel_scale``.
At run time it is evaluated in numpy from the loaded weights (a few microseconds), and the
mark index and terminal logic (brake at the last mark, ``done`` once standing) are those of
:class:`control.pursuit.MarkTracker`.

Weights ship as ``control/data/tracker.pt`` (a torch ``state_dict``), the same arrays as
``tracker.npz`` (what is loaded at run time: no torch import), and ``tracker.json``
(architecture, the configs that produced them and the held-out metrics).
"""

from __future__ import annotations

import importlib.resources
import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from control.errors import ControlError
from control.pursuit import (
    CURVATURE_OFFSETS,
    LOOKAHEAD_OFFSETS,
    MarkTracker,
    PathBatch,
    TrackerConfig,
    TrackState,
    _clip,
    to_car_frame,
    wrap_angle,
)
from control.types import VehicleParams

__all__ = ["FEATURE_NAMES", "LEGACY_FEATURE_NAMES", "NNTracker", "features"]

FloatArray = NDArray[np.float64]

LOOK_SCALE = 6.0  # [m] lookahead coordinates are divided by this
DIST_CAP = 12.0  # [m] distance to the last mark is capped at this
CURV_HALF = 1.0  # [m] curvature from the tangent change over +-CURV_HALF
_QUERY = np.array(
    [*LOOKAHEAD_OFFSETS, *(o + CURV_HALF for o in CURVATURE_OFFSETS)]
    + [o - CURV_HALF for o in CURVATURE_OFFSETS]
)

FEATURE_NAMES: tuple[str, ...] = (
    "cross_track/2",
    "sin_heading_err",
    "cos_heading_err",
    "v/max_speed",
    "steer/max_steer",
    "d_left/12",
    "sqrt(d_left/12)",
    *(f"look{o:g}_{ax}" for o in LOOKAHEAD_OFFSETS for ax in ("x", "y")),
    *(f"curv{o:g}*r_min" for o in CURVATURE_OFFSETS),
    "gear",
    "manoeuvre",
)
#: the features of the first, forward-only weights: without ``gear`` and ``manoeuvre``
LEGACY_FEATURE_NAMES: tuple[str, ...] = FEATURE_NAMES[:-2]


def features(
    paths: PathBatch,
    ts: TrackState,
    x: FloatArray,
    y: FloatArray,
    psi: FloatArray,
    v: FloatArray,
    steer: FloatArray,
    params: VehicleParams,
    gear: FloatArray | None = None,
    manoeuvre: NDArray[np.bool_] | None = None,
) -> FloatArray:
    """Feature matrix ``(N, len(FEATURE_NAMES))`` for the batch of cars and paths.

    Everything in the travel frame (:func:`control.pursuit.to_travel_frame`), so a reverse
    segment looks like a forward one; ``gear`` (+1/-1, default +1) tells the network which it is
    (the speed regime differs), ``manoeuvre`` (1 for marks with gears, default 0) whether the
    expert tracks it as a manoeuvre (see :func:`control.pursuit.expert_command`).
    """
    n = len(x)
    out = np.empty((n, len(FEATURE_NAMES)))
    out[:, 0] = _clip(ts.cross, -4.0, 4.0) / 2.0
    out[:, 1] = np.sin(ts.heading_err)
    out[:, 2] = np.cos(ts.heading_err)
    out[:, 3] = v / params.max_speed
    out[:, 4] = steer / params.max_steer
    d = _clip(ts.d_left, -2.0, DIST_CAP) / DIST_CAP
    out[:, 5] = d
    out[:, 6] = np.sqrt(np.maximum(d, 0.0))
    k = len(LOOKAHEAD_OFFSETS)
    c = len(CURVATURE_OFFSETS)
    q = ts.s[:, None] + _QUERY[None, :]  # lookahead points, then curvature +-1 m (one lookup)
    px, py, hd = paths.sample(q)
    lx, ly = to_car_frame(px[:, :k], py[:, :k], x, y, psi)
    out[:, 7 : 7 + 2 * k : 2] = lx / LOOK_SCALE
    out[:, 8 : 8 + 2 * k : 2] = ly / LOOK_SCALE
    curv = wrap_angle(hd[:, k : k + c] - hd[:, k + c :]) / (2 * CURV_HALF)
    out[:, 7 + 2 * k : 7 + 2 * k + c] = _clip(curv * params.min_turning_radius, -3.0, 3.0)
    out[:, -2] = 1.0 if gear is None else gear
    out[:, -1] = 0.0 if manoeuvre is None else manoeuvre
    return out


def mlp_forward(layers: list[tuple[FloatArray, FloatArray]], feats: FloatArray) -> FloatArray:
    """tanh MLP in numpy; the last layer is linear. ``layers`` are ``(W (out, in), b (out,))``."""
    h = feats
    for i, (w, b) in enumerate(layers):
        h = h @ w.T + b
        if i < len(layers) - 1:
            h = np.tanh(h)
    return h


def _as_array(t: Any) -> FloatArray:
    """A torch tensor or a numpy array as float64 numpy."""
    if hasattr(t, "detach"):
        t = t.detach().cpu().numpy()
    return np.asarray(t, dtype=np.float64)


def _layers_from_state_dict(state: dict[str, Any]) -> list[tuple[FloatArray, FloatArray]]:
    """``net.{i}.weight`` / ``net.{i}.bias`` pairs (an ``nn.Sequential`` named ``net``) in order."""
    idx = sorted(
        {int(k.split(".")[1]) for k in state if k.startswith("net.") and k.endswith(".weight")}
    )
    if not idx:
        raise ControlError("weights file has no 'net.<i>.weight' tensors; is it a tracker.pt?")
    layers = []
    for i in idx:
        try:
            w = _as_array(state[f"net.{i}.weight"])
            b = _as_array(state[f"net.{i}.bias"])
        except (KeyError, AttributeError) as exc:
            raise ControlError(f"weights file lacks a proper tensor for layer {i}: {exc}") from exc
        layers.append((w, b))
    for (w0, _), (w1, _) in zip(layers, layers[1:], strict=False):
        if w1.shape[1] != w0.shape[0]:
            raise ControlError("weights file has layers of mismatching sizes; retrain the tracker")
    n_in = layers[0][0].shape[1]
    if n_in not in (len(FEATURE_NAMES), len(LEGACY_FEATURE_NAMES)) or layers[-1][0].shape[0] != 2:
        raise ControlError(
            f"weights expect {n_in} inputs / {layers[-1][0].shape[0]} outputs, "
            f"this code uses {len(FEATURE_NAMES)} (or {len(LEGACY_FEATURE_NAMES)} without gear and "
            "manoeuvre) / 2; retrain with `parkcosim train-nn`"
        )
    return layers


def _load_bytes(pt: bytes, meta_text: str, source: str) -> tuple[list, dict[str, Any]]:
    try:
        meta = json.loads(meta_text)
    except json.JSONDecodeError as exc:
        raise ControlError(f"tracker config {source} is not valid JSON ({exc}); retrain") from exc
    if source.endswith(".npz"):  # the same state_dict as plain arrays: no torch import
        try:
            with np.load(io.BytesIO(pt), allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
        except (OSError, ValueError) as exc:
            raise ControlError(
                f"cannot read tracker weights {source} ({exc}); the file is corrupt - retrain "
                "with `parkcosim train-nn --out FILE`"
            ) from exc
        return _layers_from_state_dict(arrays), meta
    import torch  # imported lazily: only loading a .pt needs it (~0.8 s)

    try:
        state = torch.load(io.BytesIO(pt), map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types for corrupt files
        raise ControlError(
            f"cannot read tracker weights {source} ({type(exc).__name__}: {exc}); the file is "
            "corrupt or not a torch state_dict - retrain with `parkcosim train-nn --out FILE`"
        ) from exc
    if not isinstance(state, dict):
        raise ControlError(f"tracker weights {source} do not hold a state_dict; retrain")
    return _layers_from_state_dict(state), meta


class NNTracker(MarkTracker):
    """Mark-following MLP with the interface of :class:`control.pursuit.PurePursuit`."""

    def __init__(
        self,
        layers: list[tuple[FloatArray, FloatArray]],
        config: TrackerConfig | None = None,
        params: VehicleParams | None = None,
        meta: dict[str, Any] | None = None,
    ) -> None:
        """Build from numpy layers ``[(W, b), ...]`` (see :func:`mlp_forward`)."""
        super().__init__(config, params)
        self.layers = [(np.asarray(w, float), np.asarray(b, float)) for w, b in layers]
        self.meta = meta or {}
        # weights of the first, forward-only training take the features without ``gear``
        self.n_inputs = int(self.layers[0][0].shape[1])

    @classmethod
    def load(cls, weights: Path | str, params: VehicleParams | None = None) -> NNTracker:
        """Load ``weights`` (``.pt``, or the same arrays as ``.npz``) and the ``.json`` next to
        it (same stem)."""
        pt_path = Path(weights)
        json_path = pt_path.with_suffix(".json")
        for p in (pt_path, json_path):
            if not p.is_file():
                raise ControlError(
                    f"tracker file {p} not found; train one with `parkcosim train-nn --out "
                    f"{pt_path}` (it writes both the .pt and the .json)"
                )
        layers, meta = _load_bytes(pt_path.read_bytes(), json_path.read_text(), str(pt_path))
        return cls._from_meta(layers, meta, params)

    @classmethod
    def load_default(cls, params: VehicleParams | None = None, name: str = "tracker") -> NNTracker:
        """Load the weights shipped in the package (``control/data/<name>.npz``, the arrays of
        ``<name>.pt``, so that no torch import is needed), offline.

        ``name="tracker_gear"`` loads the weights trained with reverse segments while they are
        not yet the default.
        """
        base = importlib.resources.files("control").joinpath("data")
        js = base.joinpath(f"{name}.json")
        for file in (f"{name}.npz", f"{name}.pt"):
            weights = base.joinpath(file)
            if weights.is_file() and js.is_file():
                layers, meta = _load_bytes(
                    weights.read_bytes(), js.read_text(), f"control/data/{file}"
                )
                return cls._from_meta(layers, meta, params)
        raise ControlError(
            f"the shipped tracker weights control/data/{name}.npz (or .pt) and .json are missing "
            "from the installation; reinstall parkcosim or run `parkcosim train-nn`"
        )

    @classmethod
    def _from_meta(
        cls, layers: list, meta: dict[str, Any], params: VehicleParams | None
    ) -> NNTracker:
        try:
            cfg = TrackerConfig.from_dict(meta["tracker_config"])
        except (KeyError, TypeError) as exc:
            raise ControlError(
                "tracker JSON lacks a valid 'tracker_config' object; retrain the tracker"
            ) from exc
        names = meta.get("features")
        legacy = layers[0][0].shape[1] == len(LEGACY_FEATURE_NAMES)
        expected = LEGACY_FEATURE_NAMES if legacy else FEATURE_NAMES
        if names is not None and tuple(names) != expected:
            raise ControlError(
                "tracker weights were trained on other features than this code computes; retrain"
            )
        return cls(layers, cfg, params, meta)

    @property
    def uses_gear(self) -> bool:
        """True when the weights take the ``gear`` and ``manoeuvre`` features (trained with
        reverse segments)."""
        return self.n_inputs == len(FEATURE_NAMES)

    def predict(self, feats: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Batch inference: ``(steer [rad], accel [m/s^2])`` clipped to the vehicle limits.

        ``feats`` has the columns of :data:`FEATURE_NAMES` (legacy weights use all but the last).
        """
        if feats.shape[1] != self.n_inputs:
            feats = np.ascontiguousarray(feats[:, : self.n_inputs])
        out = mlp_forward(self.layers, feats)
        p = self.params
        steer = _clip(out[:, 0] * p.max_steer, -p.max_steer, p.max_steer)
        accel = _clip(out[:, 1] * self.config.accel_scale, -p.max_decel, p.max_accel)
        return steer, accel

    def _policy(
        self, paths: PathBatch, ts: TrackState, x: FloatArray, y: FloatArray, psi: FloatArray,
        v: FloatArray, steer: FloatArray, gear: FloatArray, manoeuvre: NDArray[np.bool_] | None,
    ) -> tuple[float, float]:  # fmt: skip
        f = features(paths, ts, x, y, psi, v, steer, self.params, gear, manoeuvre)
        st, ac = self.predict(f)
        out_steer, out_accel = float(st[0]), float(ac[0])
        if not (math.isfinite(out_steer) and math.isfinite(out_accel)):
            raise ControlError("NN tracker produced a non-finite command; the weights are broken")
        return out_steer, out_accel
