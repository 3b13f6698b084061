"""Seek populations: per-seek drive and seek parameters drawn by seek id.

A :class:`Population` is the ``[population]`` section: the distribution of seek
distances, directions, VCM gain factors, temperatures, friction and noise levels.
Campaigns (:mod:`vsme.campaign`) and the random-seek experiments of ``vsme reproduce``
(:mod:`vsme.experiments.random_seeks`) draw their seeks from one.

Every parameter of seek ``i`` is a function of ``(seed, i)`` only: it is drawn from
the counter-based generator of :mod:`vsme.simulate.rng`, keyed by
``seek_key(seed, i, STREAM_PARAMS + j)`` for parameter ``j``, never from a
sequential generator. So a chunk ``[start, stop)`` of a campaign is the same
whichever process computes it, with whatever chunk size, in whatever order.

Parameter streams (``STREAM_PARAMS + j``): 0 distance, 1 direction, 2 VCM gain
factor, 3 temperature (mixed populations), 4 friction level, 5 disturbance level.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._errors import ConfigError, ParameterError
from ..config.loader import Config
from .rng import STREAM_PARAMS, seek_key, uniform_np
from .spec import SeekSpec

__all__ = ["Population", "PARAM_COLUMNS", "draw_uniforms"]

#: Per-seek parameter columns of a campaign table (besides ``seek_id`` and the metrics).
PARAM_COLUMNS = ("distance_tracks", "gain_factor", "temperature_scale", "friction_level", "disturbance_level")

Array = NDArray[np.float64]

_S_DIST, _S_DIR, _S_GAIN, _S_TEMP, _S_FRIC, _S_DIST_LEVEL = range(6)


def draw_uniforms(seed: int, seek_ids: NDArray[np.uint64], stream: int) -> Array:
    """Uniforms on (0, 1), one per seek id, from parameter stream ``stream`` (>= 0).

    Parameters
    ----------
    seed : int
        Campaign seed.
    seek_ids : ndarray of uint64
    stream : int
        Offset above :data:`vsme.simulate.rng.STREAM_PARAMS`.
    """
    return uniform_np(seek_key(seed, seek_ids, STREAM_PARAMS + stream), 0)


def _range(cfg: Config, key: str, positive: bool = False) -> tuple[float, float]:
    lo, hi = (float(x) for x in cfg.population[key])
    if lo > hi:
        raise ConfigError(f"population.{key}", f"expected [lo, hi] with lo <= hi, got [{lo:g}, {hi:g}]")
    if positive and lo <= 0.0:
        raise ConfigError(f"population.{key}", f"must be > 0, got lo = {lo:g}")
    return lo, hi


def _uniform_range(lo: float, hi: float, u: Array) -> Array:
    return np.full(u.shape, lo) if lo == hi else lo + (hi - lo) * u


@dataclass(frozen=True)
class Population:
    """A seek population (the ``[population]`` section, validated).

    Attributes
    ----------
    distance : {"uniform", "log_uniform"}
    distance_min, distance_max : float
        Range of ``|distance|`` (tracks); whole-track bounds when ``whole_tracks``.
    whole_tracks : bool
    direction : {"random", "forward", "backward"}
    gain_factor, friction_level, disturbance_level : (float, float)
        Uniform ranges.
    temperature : str or float
        ``normal``, ``special``, ``mixed`` or a friction scale.
    special_scale : float
        Friction scale of the special temperature (``[drive] special_scale``).
    special_fraction : float
        Share of special-temperature seeks when ``temperature == "mixed"``.
    estimator : {"vsme", "conventional"}
    law : {"eq41", "eq42", "none"}
        ``[population] law``, default ``[vsm] law``.
    """

    distance: str
    distance_min: float
    distance_max: float
    whole_tracks: bool
    direction: str
    gain_factor: tuple[float, float]
    temperature: str | float
    special_scale: float
    special_fraction: float
    friction_level: tuple[float, float]
    disturbance_level: tuple[float, float]
    estimator: str
    law: str

    @classmethod
    def from_config(cls, cfg: Config) -> Population:
        """Validate ``[population]`` (cross-key checks the schema cannot express).

        ``distance_max_tracks`` defaults to the drive's stroke (``[drive]
        stroke_tracks``) and may not exceed it: a population holds only seeks that
        ``vsme seek`` accepts.
        """
        p = cfg.population
        stroke = float(cfg.drive.stroke_tracks)
        dmin = float(p.distance_min_tracks)
        dmax = stroke if p.distance_max_tracks is None else float(p.distance_max_tracks)
        if dmax > stroke:
            raise ConfigError("population.distance_max_tracks",
                              f"must be <= the stroke ([drive] stroke_tracks = {stroke:g}), got {dmax:g}")
        if p.whole_tracks:
            dmin, dmax = float(math.ceil(dmin)), float(math.floor(dmax))
            if dmin > dmax:
                raise ConfigError("population.distance_min_tracks",
                                  f"no whole track between distance_min_tracks = {p.distance_min_tracks:g} and "
                                  f"distance_max_tracks = {p.distance_max_tracks:g}")
        elif dmin > dmax:
            raise ConfigError("population.distance_min_tracks",
                              f"must be <= distance_max_tracks ({dmax:g}), got {dmin:g}")
        return cls(
            distance=p.distance, distance_min=dmin, distance_max=dmax, whole_tracks=bool(p.whole_tracks),
            direction=p.direction, gain_factor=_range(cfg, "gain_factor", positive=True),
            temperature=p.temperature, special_scale=float(cfg.drive.special_scale),
            special_fraction=float(p.special_fraction), friction_level=_range(cfg, "friction_level"),
            disturbance_level=_range(cfg, "disturbance_level"), estimator=p.estimator,
            law=str(cfg.vsm.law if p.law is None else p.law),
        )

    # ------------------------------------------------------------------ labels
    def temperature_label(self, scale: float) -> str:
        """Human label of a temperature scale value of this population."""
        if scale == 1.0 and self.temperature in ("normal", "mixed"):
            return "normal"
        if scale == self.special_scale and self.temperature in ("special", "mixed"):
            return "special"
        return f"scale {scale:g}"

    def describe(self) -> dict[str, Any]:
        """Plain dict for reports."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}

    # ------------------------------------------------------------------ draws
    def draw(self, seed: int, start: int, stop: int) -> dict[str, Any]:
        """Parameters of seeks ``start .. stop - 1``.

        Returns
        -------
        dict
            ``seek_id`` (uint64) and every :data:`PARAM_COLUMNS` entry (float64), all
            of length ``stop - start``. ``distance_tracks`` is signed.
        """
        if not 0 <= start < stop:
            raise ParameterError("start", f"need 0 <= start < stop, got {start}, {stop}")
        ids = np.arange(start, stop, dtype=np.uint64)
        u = lambda s: draw_uniforms(seed, ids, s)  # noqa: E731
        lo, hi = self.distance_min, self.distance_max
        ud = u(_S_DIST)
        if self.distance == "uniform":
            if self.whole_tracks:
                d = lo + np.floor((hi - lo + 1.0) * ud)
            else:
                d = lo + (hi - lo) * ud
        else:
            d = np.exp(math.log(lo) + (math.log(hi) - math.log(lo)) * ud)
            if self.whole_tracks:
                d = np.floor(d + 0.5)
        d = np.clip(d, lo, hi)
        if self.direction == "random":
            d = np.where(u(_S_DIR) < 0.5, -d, d)
        elif self.direction == "backward":
            d = -d
        if self.temperature == "normal":
            temp = np.ones(ids.size)
        elif self.temperature == "special":
            temp = np.full(ids.size, self.special_scale)
        elif self.temperature == "mixed":
            temp = np.where(u(_S_TEMP) < self.special_fraction, self.special_scale, 1.0)
        else:
            temp = np.full(ids.size, float(self.temperature))
        return {
            "seek_id": ids,
            "distance_tracks": d.astype(np.float64),
            "gain_factor": _uniform_range(*self.gain_factor, u(_S_GAIN)),
            "temperature_scale": temp,
            "friction_level": _uniform_range(*self.friction_level, u(_S_FRIC)),
            "disturbance_level": _uniform_range(*self.disturbance_level, u(_S_DIST_LEVEL)),
        }

    def spec(self, params: dict[str, Any]) -> SeekSpec:
        """The engine's :class:`~vsme.simulate.spec.SeekSpec` of drawn parameters."""
        return SeekSpec(params["distance_tracks"], params["gain_factor"],
                        params["temperature_scale"] * params["friction_level"], params["disturbance_level"],
                        params["seek_id"])
