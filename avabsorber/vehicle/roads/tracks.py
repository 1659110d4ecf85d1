"""Road tracks: which track drives each road contact of a model, and how late.

A model with several road contacts has one disturbance column per contact
(B1 of shape (*S, n, r)).  The contacts are driven by q <= r independent road
*tracks* (left and right, say): column j sees the velocity of track k_j late
by tau_j.  :class:`RoadTracks` holds the k_j and tau_j; :func:`wheelbase` and
:func:`model_tracks` give the wheelbase delay tau = L / V of a car at speed V,
:func:`left_right_intensity` the intensity of a left and a right track.  A
closed loop (:class:`~avabsorber.vehicle.closed_loop.ClosedLoop`) carries its
tracks, and every measure of it uses their exact delays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...numerics._checks import _array, _at, _positive
from ..models.model import load_model
from .road import IntensityMatrix

__all__ = ["RoadTracks", "road_tracks", "wheelbase", "model_tracks", "left_right_intensity", "independent_tracks"]


@dataclass(frozen=True)
class RoadTracks:
    """Which road track drives each disturbance column of a model, and how late.

    Attributes
    ----------
    track : tuple of int, length r
        ``track[j]`` = k_j, the track (0 .. q-1) whose velocity drives column j
        of B1; every track drives at least one column.
    delay : ndarray, shape (*S, r)
        tau_j [s], finite and nonnegative: column j sees its track tau_j late.
        Batch axes broadcast like the designs'.
    """

    track: tuple
    delay: np.ndarray

    def __post_init__(self) -> None:
        track = self.track
        if isinstance(track, (str, bytes)) or not hasattr(track, "__len__"):
            raise TypeError(f"track must be a sequence of track indices (int), one per disturbance column; "
                            f"got {type(track).__name__} {track!r:.60}")
        track = tuple(track)
        if not track or not all(isinstance(k, (int, np.integer)) and not isinstance(k, (bool, np.bool_))
                                and k >= 0 for k in track):
            raise ValueError(f"track must be a non-empty sequence of nonnegative integers (the track of "
                             f"each disturbance column); got {track!r:.80}")
        track = tuple(int(k) for k in track)
        unused = sorted(set(range(max(track) + 1)) - set(track))
        if unused:
            raise ValueError(f"track must use every track 0 .. {max(track)} (number them from 0); "
                             f"no column is on track {', '.join(map(str, unused))}: got {track}")
        delay = _array("delay (seconds per disturbance column)", self.delay, 1)
        if delay.shape[-1] != len(track):
            raise ValueError(f"delay must have shape (..., {len(track)}): one delay per column of track "
                             f"{track}; got shape {delay.shape}")
        if (delay < 0).any():
            bad = (delay < 0).any(axis=-1)
            raise ValueError(f"delay must be nonnegative [s] (a column cannot see its road early); "
                             f"got {delay.min():g}{_at(bad)}")
        object.__setattr__(self, "track", track)
        object.__setattr__(self, "delay", np.array(delay))

    @classmethod
    def _checked(cls, track: tuple, delay: np.ndarray) -> "RoadTracks":
        """Tracks already validated (the same tie, its delays broadcast to a batch): no checks again."""
        out = object.__new__(cls)
        object.__setattr__(out, "track", track)
        object.__setattr__(out, "delay", delay)
        return out

    @property
    def r(self) -> int:
        """Number of disturbance columns."""
        return len(self.track)

    @property
    def q(self) -> int:
        """Number of independent tracks."""
        return max(self.track) + 1

    @property
    def shape(self) -> tuple:
        """Batch shape of the delays."""
        return self.delay.shape[:-1]

    def combination(self) -> np.ndarray:
        """E0 of shape (r, q), E0[j, k] = 1 where column j is on track k (the tie without delay)."""
        E = np.zeros((self.r, self.q))
        E[np.arange(self.r), self.track] = 1.0
        return E

    def delayed_columns(self) -> tuple:
        """Indices of the columns whose delay is positive for some member."""
        return tuple(int(j) for j in np.flatnonzero((self.delay > 0).reshape(-1, self.r).any(axis=0)))


def road_tracks(track, delay) -> RoadTracks:
    """The tie of r disturbance columns to q tracks; see :class:`RoadTracks`.

    Parameters
    ----------
    track : sequence of int, length r
        Track of each column (0 .. q-1).
    delay : array_like, shape (*S, r)
        Delay of each column [s], nonnegative.
    """
    return RoadTracks(track, delay)


def wheelbase(V, L, rear, track=None) -> RoadTracks:
    """Front and rear contacts tied by the wheelbase delay tau = L / V.

    Parameters
    ----------
    V : float or array_like, shape S
        Speed [m/s], finite and positive.
    L : float or array_like, shape S
        Wheelbase [m], finite and positive (broadcasts with V).
    rear : sequence of bool, length r
        True for the columns of B1 that are rear contacts: they see their
        track tau later than the front ones.
    track : sequence of int, length r, optional
        Track of each column: all on track 0 by default (a half car); for a
        full car with columns (front left, front right, rear left, rear
        right), ``track=(0, 1, 0, 1)``.

    Returns
    -------
    RoadTracks
        delay[..., j] = tau for the rear columns, 0 for the front ones.

    Examples
    --------
    >>> wheelbase(20.0, 2.5, rear=(False, True)).delay
    array([0.   , 0.125])
    """
    V = _positive("V (vehicle speed, m/s)", V)
    L = _positive("L (wheelbase, m)", L)
    if isinstance(rear, (str, bytes)) or not hasattr(rear, "__len__") or not len(rear):
        raise TypeError(f"rear must be a non-empty sequence of bools (True for a rear contact), one per "
                        f"disturbance column; got {rear!r:.60}")
    if not all(isinstance(b, (bool, np.bool_)) for b in rear):
        raise TypeError(f"rear must hold bools (True for a rear contact); got {tuple(rear)!r:.80}")
    rear = np.array(rear, dtype=float)
    track = (0,) * rear.size if track is None else track
    try:
        tau = L / V
    except ValueError:
        raise ValueError(f"V {V.shape} and L {L.shape} must broadcast to one shape") from None
    return RoadTracks(track, tau[..., None] * rear)


def model_tracks(model, V, track=None, **values) -> RoadTracks:
    """The wheelbase delays of a model from its road contacts' positions, at speed V.

    A generated model records the lever arm of each road contact along the
    vehicle in ``ROAD_POSITIONS`` (``"a"`` ahead of the centre of mass,
    ``"-b"`` behind it).  The foremost contacts see the road first; contact j
    sees it tau_j = (x_max - x_j) / V later.

    Parameters
    ----------
    model : str, path or Model
        A model whose module has ``ROAD_POSITIONS``, one per disturbance.
    V : float or array_like, shape S
        Speed [m/s], finite and positive.
    track : sequence of int, optional
        Track of each contact.  By default the i-th contact at each position
        (in the model's order: left before right) is on track i, which
        needs the same number of contacts at every position.
    **values
        The model's parameters (at least the lever arms the positions name;
        others are ignored).

    Returns
    -------
    RoadTracks
    """
    model = load_model(model)
    positions = getattr(model.module, "ROAD_POSITIONS", None)
    if positions is None or len(positions) != len(model.disturbances) or not all(positions):
        raise ValueError(f"{model.name}: the model does not record where its road contacts are (ROAD_POSITIONS "
                         f"{positions!r} for disturbances {', '.join(model.disturbances)}); use "
                         "wheelbase(V, L, rear=...) instead")
    V = _positive("V (vehicle speed, m/s)", V)
    x = []
    for pos in positions:
        sign, name = (-1.0, pos[1:]) if pos.startswith("-") else (1.0, pos)
        if name not in values:
            raise TypeError(f"{model.name}: missing parameter {name!r} (the lever arm of a road contact)")
        x.append(sign * _positive(f"{name} (lever arm of a road contact, m)", values[name]))
    try:
        x = np.stack(np.broadcast_arrays(*x), axis=-1)
        delay = (x.max(axis=-1, keepdims=True) - x) / V[..., None]
    except ValueError:
        raise ValueError(f"V {V.shape} and the lever arms must broadcast to one shape") from None
    if track is None:
        by_position: dict = {}
        track = tuple(by_position.setdefault(p, []).append(j) or len(by_position[p]) - 1
                      for j, p in enumerate(positions))
        counts = {len(v) for v in by_position.values()}
        if len(counts) > 1:
            raise ValueError(f"{model.name}: the contacts at the positions {positions} are not the same number "
                             "at each position; give track= (the track of each contact)")
    return RoadTracks(track, delay)


def left_right_intensity(W, correlation=0.0) -> IntensityMatrix:
    """Intensity of a left and a right track: W [[1, rho], [rho, 1]].

    Parameters
    ----------
    W : float or array_like, shape S
        Two-sided intensity of each track's velocity [m^2/s], nonnegative
        (e.g. :func:`~avabsorber.vehicle.road.iso_intensity`).
    correlation : float or array_like, shape S
        rho in [-1, 1]: 0 for independent tracks, 1 for identical ones.

    Returns
    -------
    IntensityMatrix, shape (*S, 2, 2)
    """
    w = _array("W (noise intensity)", W, 0)
    if (w < 0).any():
        raise ValueError(f"W (noise intensity) must be finite and nonnegative; got {w.min():g}")
    rho = _array("correlation", correlation, 0)
    if (np.abs(rho) > 1).any():
        raise ValueError(f"correlation must lie in [-1, 1]; got {rho.flat[np.argmax(np.abs(rho))]:g}")
    try:
        w, rho = np.broadcast_arrays(w, rho)
    except ValueError:
        raise ValueError(f"W {w.shape} and correlation {rho.shape} must broadcast to one shape") from None
    M = np.empty(w.shape + (2, 2))
    M[..., 0, 0] = M[..., 1, 1] = w
    M[..., 0, 1] = M[..., 1, 0] = w * rho
    return IntensityMatrix(M)


def _tracks(tracks, r: int) -> RoadTracks:
    if not isinstance(tracks, RoadTracks):
        raise TypeError(f"tracks must be a RoadTracks (from wheelbase or road_tracks); got "
                        f"{type(tracks).__name__}")
    if tracks.r != r:
        raise ValueError(f"tracks must tie the {r} disturbance column(s) of the system; it ties {tracks.r} "
                         f"(track {tracks.track})")
    return tracks


def independent_tracks(r: int) -> RoadTracks:
    """r columns, each its own track, none delayed: the tie of a model whose road inputs are independent."""
    return RoadTracks._checked(tuple(range(r)), np.zeros(r))


def _trivial(tracks: RoadTracks) -> bool:
    """True when no column is delayed and every column is its own track (the tie is the identity)."""
    return tracks.track == tuple(range(tracks.r)) and not (tracks.delay > 0).any()


def _track_names(model, tracks: RoadTracks) -> tuple:
    """Each track named by the disturbance of its least delayed column (its front contact)."""
    delay = tracks.delay.reshape(-1, tracks.r).max(axis=0)
    names = []
    for k in range(tracks.q):
        cols = [j for j, t in enumerate(tracks.track) if t == k]
        names.append(model.disturbances[min(cols, key=lambda j: delay[j])])
    return tuple(names)
