"""Section ``[reproduce]``: sizes, seeds and choices of ``vsme reproduce``.

Every experimental choice that the paper leaves open is a key here, so that the
report can quote it and a user can change it in a TOML file.

Seek-id ranges: every experiment draws its noise (and the random seeks their
distances) from counters keyed by ``(seed, seek_id)`` (:mod:`vsme.simulate.rng`);
the ranges below are disjoint, so the calibration, tuning and evaluation sets of the
random-seek experiment never share a seek.
"""

from __future__ import annotations

from .keys import Section, integer, number, numbers

__all__ = ["REPRODUCE"]

REPRODUCE: Section = {
    "seed": integer(2005, "noise seed of every experiment (counter-based, keyed by seek id)", lo=0, hi=2**62),
    # --- sinusoidal tracking (Figs. 5-7)
    "sin_amplitude_500_tracks": number(
        1.0, "amplitude of the 500 Hz reference (tracks), Figs. 5-6", lo=0, lo_open=True
    ),
    "sin_amplitude_5000_tracks": number(0.1, "amplitude of the 5 kHz reference (tracks), Fig. 7", lo=0, lo_open=True),
    "sin_gain_factor": number(
        1.3, "actual / nominal VCM gain of the perturbed runs (paper: +30 %)", lo=0, lo_open=True
    ),
    "sin_ramp_s": number(2.0e-3, "raised-cosine fade-in of the sinusoid (s)", lo=0.0, hi=10.0),
    "sin_discard_s": number(5.0e-3, "start of the steady part over which RMS values are taken (s)", lo=0.0, hi=10.0),
    "sin_record_s": number(0.1, "record length of each sinusoidal run (s)", lo=0, lo_open=True, hi=10.0),
    "sin_runs": integer(8, "independent noise realisations averaged per case", lo=1, hi=1000),
    # --- open loop (Fig. 4)
    "ol_record_s": number(8.0, "record length of the loop-identification run (s)", lo=0, lo_open=True, hi=40.0),
    "ol_excitation_tracks": number(
        0.05, "RMS of the white excitation added to the measurement, per frame (tracks)", lo=0, lo_open=True
    ),
    "ol_nperseg": integer(1024, "Welch segment length (frames)", lo=16, hi=2**20),
    "ol_coherence_min": number(0.9, "coherence above which the Welch estimate is trusted", lo=0, hi=1.0, hi_open=True),
    # --- 8-track seeks (Figs. 8-9)
    "seek8_tracks": number(8.0, "short-seek distance (tracks), Fig. 8", lo=0, lo_open=True),
    "seek8_gain_factor": number(0.7, "actual / nominal VCM gain of the short seeks (paper: -30 %)", lo=0, lo_open=True),
    "seek8_repeats": integer(5, "seeks per direction (paper: five forward, five backward)", lo=1, hi=1000),
    # --- symptom (Fig. 10) and random seeks (Figs. 11-12)
    "symptom_after_s": number(
        1.0e-2, "record after the end of the full-stroke reference (s), Fig. 10", lo=0, lo_open=True, hi=10.0
    ),
    "random_seeks": integer(5000, "evaluation seeks per controller (paper: more than 1000)", lo=1, hi=10**7),
    "calibration_seeks": integer(
        1000, "calibration-set seeks per temperature of the drive calibration (conventional only)", lo=1, hi=10**7
    ),
    "tuning_seeks": integer(1000, "tuning seeks of gamma (Eq. 42)", lo=1, hi=10**7),
    "strip_seeks": integer(8, "consecutive seeks shown in the Figs. 11-12 strip", lo=1, hi=64),
    "calibration_maxiter": integer(
        20, "differential-evolution generations of the drive calibration (--recalibrate)", lo=0, hi=1000
    ),
    "calibration_popsize": integer(8, "differential-evolution population per parameter", lo=1, hi=100),
    "calibration_seed": integer(1, "seed of the differential evolution", lo=0, hi=2**32 - 1),
    "calibration_polish": integer(
        120, "Nelder-Mead evaluations refining the best drive after the evolution", lo=0, hi=100000
    ),
    "readings_seeks": integer(
        2000, "log-uniform tuning seeks per temperature that choose the integral reading", lo=1, hi=10**7
    ),
    "every_seek_seeks": integer(
        5000, "log-uniform evaluation seeks per temperature (VSME vs conventional by decade)", lo=1, hi=10**7
    ),
    "ablation_seeks": integer(2000, "evaluation seeks per temperature and variant of the ablation", lo=1, hi=10**7),
    "sensitivity_seeks": integer(
        30000, "seeks per controller of the friction x VCM gain map (one campaign each)", lo=1, hi=10**7
    ),
    "sensitivity_friction": numbers(
        [0.5, 4.0], "friction scale range [lo, hi] of the map (x normal temperature)", lo=0.0, hi=100.0, length=2
    ),
    "sensitivity_gain": numbers(
        [0.7, 1.3], "VCM gain factor range [lo, hi] of the map", lo=0, lo_open=True, hi=10.0, length=2
    ),
    "sensitivity_bins": integer(6, "bins per axis of the map", lo=2, hi=20),
    "sensitivity_damping": numbers(
        [0.5, 2.0],
        "multipliers of the lowest mode's damping: one slice of the map each, beside the calibrated drive's (1)",
        lo=0,
        lo_open=True,
        hi=50.0,
    ),
    "sensitivity_damping_seeks": integer(6000, "seeks per controller of each damping slice of the map", lo=1, hi=10**7),
    "robustness_seeks": integer(
        1000, "seeks per controller and cell of the robustness matrix (gain x temperature x population)", lo=1,
        hi=10**7,
    ),
    "release_curve_seeks": integer(
        300, "seeks per cell and release delay of the integral-release sensitivity curve", lo=1, hi=10**7
    ),
    "robust_tuning_seeks": integer(
        1000, "--recalibrate: seeks per cell and candidate of the population rule (reference, integral release)",
        lo=1, hi=10**7,
    ),
    "follow_records": integer(8, "track-following records per controller, temperature and gain factor (the "
                                 "3-sigma's interval; [follow] duration_s each)", lo=2, hi=4096),
    "gamma_grid": numbers(
        [0.0, 0.1, 0.25, 0.5, 1.0, 2.0, 4.0], "gamma values tried on the tuning set (Eq. 42)", lo=0.0
    ),
    "delta_noise_multiple": number(1.0, "delta rule: delta = this x the RMS PES noise (tracks)", lo=0, lo_open=True),
    "calibration_first_id": integer(1_000_000, "first seek id of the calibration set", lo=0),
    "tuning_first_id": integer(2_000_000, "first seek id of the tuning set", lo=0),
    "evaluation_first_id": integer(3_000_000, "first seek id of the evaluation set", lo=0),
    # --- --quick sizes (same experiments, fewer seeks, shorter records)
    "quick_follow_records": integer(3, "--quick: track-following records", lo=2, hi=4096),
    "quick_sin_record_s": number(0.02, "--quick: sinusoid record (s)", lo=0, lo_open=True, hi=10.0),
    "quick_sin_runs": integer(2, "--quick: sinusoid noise realisations", lo=1, hi=1000),
    "quick_ol_record_s": number(1.0, "--quick: loop-identification record (s)", lo=0, lo_open=True, hi=40.0),
    "quick_random_seeks": integer(300, "--quick: evaluation seeks per controller", lo=1, hi=10**7),
    "quick_calibration_seeks": integer(200, "--quick: calibration seeks", lo=1, hi=10**7),
    "quick_tuning_seeks": integer(100, "--quick: tuning seeks", lo=1, hi=10**7),
    "quick_readings_seeks": integer(150, "--quick: log-uniform tuning seeks of the integral reading", lo=1, hi=10**7),
    "quick_every_seek_seeks": integer(300, "--quick: log-uniform evaluation seeks per temperature", lo=1, hi=10**7),
    "quick_ablation_seeks": integer(150, "--quick: ablation seeks per temperature and variant", lo=1, hi=10**7),
    "quick_sensitivity_seeks": integer(600, "--quick: seeks per controller of the sensitivity map", lo=1, hi=10**7),
    "quick_robustness_seeks": integer(100, "--quick: seeks per controller and cell of the robustness matrix", lo=1,
                                      hi=10**7),
    "quick_release_curve_seeks": integer(40, "--quick: seeks per cell and delay of the release curve", lo=1,
                                         hi=10**7),
    "quick_robust_tuning_seeks": integer(100, "--quick: seeks per cell and candidate of the population rule", lo=1,
                                         hi=10**7),
    "quick_sensitivity_damping_seeks": integer(
        150, "--quick: seeks per controller of each damping slice", lo=1, hi=10**7
    ),
}
