"""Sections of track following: ``[follow]``, ``[cases]``, ``[secondary]``, ``[controller]``
(and its matrices) and ``[disturbance]`` (and its sources).

Units: positions in ``[disturbance] position_units`` (tracks or m at the head), torques
in ``[drive] disturbance_units`` (current-equivalent A, or rad/s^2 of pivot angle), the
secondary actuator in m at the head. Every noise-driven source is a continuous
transfer function driven by white noise of one-sided power spectral density
``noise_psd`` (its input unit squared per Hz), held over each plant step.
"""

from __future__ import annotations

from .keys import Key, Section, choice, integer, number, numbers, table

__all__ = ["FOLLOW_ENGINES", "FOLLOW", "CASES", "SECONDARY", "CONTROLLER", "CONTROLLER_MATRICES", "DISTURBANCE", "RRO",
           "SHAPED_NOISE", "FAN", "WINDAGE", "strings"]

#: ``[follow] engine``: what runs the records (:mod:`vsme.simulate.follow_engine`).
FOLLOW_ENGINES = ("auto", "seek", "linear")

_BIG = 1e300  # polynomial coefficients in physical units (s in rad/s)


def strings(doc: str, example: list[str]) -> Key:
    """An optional ``strs`` key: a non-empty list of strings."""
    return Key("strs", None, doc, example=example)


FOLLOW: Section = {
    "duration_s": number(0.2, "simulated time of one track-following record (s), settling transient included",
                         lo=0, lo_open=True, hi=100.0),
    "settle_s": number(0.02, "transient dropped at the start of the record (s); the statistics use the rest",
                       lo=0.0, hi=100.0),
    "substeps": integer(10, "plant steps per control update: the rate of the continuous head position error and of "
                            "the disturbances (the IEEJ benchmark: 10 at r = 2)", lo=1, hi=1000),
    "records": integer(8, "independent records (vsme's generator): the 3-sigma's interval", lo=1, hi=4096),
    "diverge_tracks": number(10.0, "head position error beyond which a record is declared diverged (tracks)",
                             lo=0, lo_open=True),
    "engine": choice("auto", "seek: the records on the seek engine (the estimator's discontinuous term, quantisers, "
                             "DAC saturation, sliding pivot friction; a single-stage drive under vsme's design); "
                             "linear: the exact lifted linear loop; auto: seek wherever it can run the loop",
                     FOLLOW_ENGINES),
}

_FACTOR = {"lo": 0.0, "lo_open": True, "hi": 10.0}
CASES: Section = {
    "names": strings("one name per case (the other keys give one number per case)", example=["LT", "RT", "HT"]),
    "gain_factor": numbers(None, "VCM gain factor of each case (times [drive] gain_factor)", example=[1.0, 1.0, 1.0],
                           **_FACTOR),
    "mode_frequency_factor": numbers(None, "factor on every [drive] mode frequency (the rigid body aside)",
                                     example=[1.04, 1.0, 0.96], **_FACTOR),
    "mode_damping_factor": numbers(None, "factor on every [drive] mode damping", example=[0.8, 1.0, 1.2], **_FACTOR),
    "secondary_frequency_factor": numbers(None, "factor on every [secondary] mode frequency",
                                          example=[1.06, 1.0, 0.94], **_FACTOR),
    "secondary_damping_factor": numbers(None, "factor on every [secondary] mode damping", example=[0.8, 1.0, 1.2],
                                        **_FACTOR),
    "secondary_gain_factor": numbers(None, "factor on the secondary actuator's gain", example=[1.0, 1.05, 0.95],
                                     **_FACTOR),
}

SECONDARY: Section = {
    "modes": table(None, "secondary actuator (PZT) modes [[freq_hz, damping, k], ...]: sum of k / (s^2 + 2 zeta w s "
                         "+ w^2), scaled to static_gain_m; absent: a single-stage drive", length=3,
                   example=[[40200.0, 0.008, 0.8], [100000.0, 0.3, 10.0]]),
    "static_gain_m": number(1.0e-8, "static displacement of the head per unit input (m)", lo=0, lo_open=True,
                            hi=1.0),
    "stroke_m": number(0.0, "stroke limit +- (m): the input is clipped to stroke_m / static_gain_m (the loop is then "
                            "saturated); 0: none", lo=0.0, hi=1.0),
}

CONTROLLER: Section = {
    "kind": choice("vsme", "the VCM stage's controller: vsme (the design of [estimator] / [regulator]) or user "
                           "([controller.vcm] and its filter)", ("vsme", "user")),
    "error_units": choice("tracks", "unit of the user controllers' input, the position error target - measured "
                                    "(tracks, m at the head or rad of pivot angle)", ("tracks", "m", "rad")),
    "structure": choice("parallel", "dual stage: parallel (both controllers see the position error) or decoupled "
                                    "(the VCM stage sees the error plus the modelled secondary displacement)",
                        ("parallel", "decoupled")),
}

#: ``[controller.vcm]``, ``[controller.vcm_filter]``, ``[controller.secondary]``,
#: ``[controller.secondary_filter]``: a discrete state space or transfer function.
CONTROLLER_MATRICES: Section = {
    "A": Key("table", None, "state matrix of the discrete controller (PES rate; a filter: the control rate)",
             magnitude=_BIG, example=[[0.5, 0.0], [0.1, 1.0]]),
    "B": Key("table", None, "input matrix, one row per state", magnitude=_BIG, example=[[1.0], [0.0]]),
    "C": Key("table", None, "output matrix, one row", magnitude=_BIG, example=[[0.3, 0.1]]),
    "D": Key("table", None, "feed-through, [[d]]", magnitude=_BIG, example=[[0.2]]),
    "num": Key("floats", None, "numerator in powers of z, highest first (instead of A, B, C, D)", magnitude=_BIG,
               example=[0.5, -0.4]),
    "den": Key("floats", None, "denominator in powers of z, highest first", magnitude=_BIG, example=[1.0, -0.9]),
}

DISTURBANCE: Section = {
    "generator": choice("vsme", "random numbers of the noise sources: vsme (counter-based normals) or benchmark (the "
                                "IEEJ benchmark program's: numpy.random.seed(seed + c), uniform on [-0.5, 0.5))",
                        ("vsme", "benchmark")),
    "seed": integer(0, "seed of every noise source", lo=0),
    "position_units": choice("tracks", "unit of the position sources: tracks or m at the head", ("tracks", "m")),
}

RRO: Section = {
    "harmonics": table(None, "repeatable runout as spindle harmonics [[n, amplitude, phase_deg], ...] (position "
                             "units)", length=3, example=[[1.0, 0.05, 0.0], [2.0, 0.01, 90.0]]),
    "table": Key("str", None, "CSV of one value per sector (header 'sector,rro'), repeated every revolution; the "
                              "path is relative to the configuration file", example="rro.csv"),
    "table_sha256": Key("str", None, "SHA-256 of the table file (checked when given)", example="9d4d..."),
    "scale": number(1.0, "position units per table value", lo=0, lo_open=True, magnitude=_BIG),
    "rpm": number(7200.0, "spindle speed (rev/min); a table needs a whole number of PES samples per revolution",
                  lo=0, lo_open=True, hi=1e6),
    "enters": choice("track", "track: the track moves (the head must follow; the error is head - track); pes: "
                              "written-in runout, seen in the PES only (the head should not follow)",
                     ("track", "pes")),
}

#: ``[disturbance.rotational_vibration]`` (torque), ``[disturbance.torque_noise]``
#: (torque) and ``[disturbance.pes_noise]`` (the measurement): shaped noise.
SHAPED_NOISE: Section = {
    "num": Key("floats", None, "numerator of the shaping filter in powers of s, highest first (output: the source's "
                               "units per unit of driving noise)", magnitude=_BIG, example=[1.0]),
    "den": Key("floats", None, "denominator in powers of s, highest first", magnitude=_BIG, example=[1.0, 1.0e3]),
    "noise_psd": number(1.0, "one-sided PSD of the white driving noise (unit^2/Hz)", lo=0.0, magnitude=_BIG),
}

FAN: Section = {
    "resonances": table(None, "fan-induced (or other) position vibration [[freq_hz, damping, gain], ...]: each "
                              "gain / (s^2 + 2 zeta w s + w^2) driven by its own noise", length=3,
                        example=[[2200.0, 0.008, 0.6]]),
    "noise_psd": number(1.0, "one-sided PSD of each resonance's white driving noise (1/Hz)", lo=0.0, magnitude=_BIG),
}

WINDAGE: Section = {
    "corner_hz": number(None, "windage torque: white noise through a first-order low-pass at this corner (Hz)",
                        lo=0, lo_open=True, hi=1e6, example=500.0),
    "noise_psd": number(0.0, "one-sided PSD of the windage torque below the corner (torque unit^2/Hz)", lo=0.0,
                        magnitude=_BIG),
}
