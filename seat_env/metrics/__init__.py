"""Performance metrics: tracking, chattering, actuator force, ISO 2631-1 ride comfort.

Offline functions take recorded arrays (time along axis 0, SI units);
:class:`EpisodeMetricsAccumulator` computes the same episode metrics streaming,
vectorised over parallel environments. ISO 2631-1:1997 frequency weightings
are available analytically (:func:`weighting_magnitude`), as digital
second-order sections (:func:`weighting_sos`, bilinear transform with
per-corner pre-warping), offline (:func:`frequency_weighted`) and causally per
step (:class:`CausalWeighting`). Formulas and sources: ``docs/metrics.md``.

Example
-------
>>> import numpy as np
>>> from seat_env.metrics import episode_metrics
>>> t = np.arange(0, 5, 1e-3)
>>> rec = dict(t=t, x_h=np.zeros_like(t), x_hd=np.zeros_like(t),
...            seat_accel=np.sin(2*np.pi*4*t), floor_accel=2*np.sin(2*np.pi*4*t),
...            actuator_force=100*np.sin(2*np.pi*0.5*t))
>>> round(episode_metrics(rec, 1e-3)["seat_ratio"], 6)
0.5
"""

from .accumulator import EpisodeMetricsAccumulator
from .core import (
    CHATTER_FILTER_ORDER,
    MTVV_TAU,
    REQUIRED_RECORD_KEYS,
    WINDOW_EPS,
    chattering_energy,
    compute_time_stats,
    crest_factor,
    end_stop_hits,
    episode_metrics,
    force_increment_ms,
    force_total_variation_rate,
    highpass_force,
    hydraulic_energy,
    hydraulic_power,
    max_abs,
    mean_ci95,
    mtvv,
    rms,
    running_rms_exponential,
    seat_ratio,
    supply_energy,
    time_at_force_limit,
    tracking_error_stats,
    vdv,
    window_mask,
)
from .seat_test import iso5982_seat_to_head, seat_value, seat_value_parts, seat_value_spectral
from .transmissibility import binned_transmissibility
from .units import METRIC_DESCRIPTIONS, METRIC_UNITS
from .weighting import (
    WEIGHTING_PARAMETERS,
    CausalSOS,
    CausalWeighting,
    butter_highpass_sos,
    frequency_weighted,
    weighting_magnitude,
    weighting_sos,
)

__all__ = [
    # the seat test (ISO 10326-1, ISO 5982)
    "seat_value",
    "seat_value_parts",
    "seat_value_spectral",
    "iso5982_seat_to_head",
    # weightings
    "WEIGHTING_PARAMETERS",
    "weighting_magnitude",
    "weighting_sos",
    "frequency_weighted",
    "butter_highpass_sos",
    "CausalSOS",
    "CausalWeighting",
    # comfort
    "rms",
    "vdv",
    "running_rms_exponential",
    "mtvv",
    "crest_factor",
    "seat_ratio",
    # tracking / chattering / actuator / stroke
    "window_mask",
    "tracking_error_stats",
    "highpass_force",
    "chattering_energy",
    "force_total_variation_rate",
    "force_increment_ms",
    "time_at_force_limit",
    "hydraulic_power",
    "hydraulic_energy",
    "supply_energy",
    "max_abs",
    "end_stop_hits",
    # cost / statistics
    "compute_time_stats",
    "mean_ci95",
    # units, transmissibility
    "METRIC_UNITS",
    "METRIC_DESCRIPTIONS",
    "binned_transmissibility",
    # episodes
    "episode_metrics",
    "EpisodeMetricsAccumulator",
    "REQUIRED_RECORD_KEYS",
    "WINDOW_EPS",
    "CHATTER_FILTER_ORDER",
    "MTVV_TAU",
]
