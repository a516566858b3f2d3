"""The chapter's Quantitative Feedback Theory design method (section 2) as a toolkit.

Public API (python-control transfer functions, frequencies in rad/s, Nichols phase in degrees and
magnitude in dB):

* plants: :class:`ParameterBox`, :class:`UncertainPlant`, :func:`minimum_phase_allpass_split`, :func:`freqresp`
* templates: :func:`templates`, :class:`Template`
* bounds (eq. (7)–(9)): :func:`eta_bounds`, :func:`stability_bounds`, :func:`sensitivity_bounds`,
  :func:`tracking_bounds`, :func:`intersect_bounds`, :class:`Bound`
* analysis (eq. (1), (4)): :func:`worst_case_eta`, :func:`robust_stability`, :func:`loop_margins`,
  :func:`information_content`, :func:`information_content_band`, :func:`ic_readings`
* design (sec. 2.2): :func:`loop_shape`, :class:`DesignResult`
* figures: :func:`plot_nichols`, :func:`plot_eta` (matplotlib imported lazily)
* the chapter's example: :func:`run_example`; CLI ``python -m baselines.qft.cli example``.
"""
from .analysis import (
    DEFAULT_OMEGA,
    StabilityReport,
    WorstCase,
    closed_loop_poles,
    crossover_frequencies,
    eta_values,
    ic_readings,
    information_content,
    information_content_band,
    loop_margins,
    robust_stability,
    worst_case_eta,
)
from .bounds import Bound, eta_bounds, intersect_bounds, sensitivity_bounds, stability_bounds, tracking_bounds
from .design import DesignResult, controller_from_params, loop_shape
from .example import chapter_controllers, chapter_plant, chapter_weights, run_example
from .plant import ParameterBox, UncertainPlant, freqresp, minimum_phase_allpass_split
from .plots import plot_eta, plot_nichols
from .templates import Template, templates

__all__ = [
    "ParameterBox", "UncertainPlant", "freqresp", "minimum_phase_allpass_split",
    "Template", "templates",
    "Bound", "eta_bounds", "stability_bounds", "sensitivity_bounds", "tracking_bounds", "intersect_bounds",
    "DEFAULT_OMEGA", "WorstCase", "StabilityReport", "eta_values", "worst_case_eta", "closed_loop_poles",
    "robust_stability", "loop_margins", "information_content", "information_content_band",
    "crossover_frequencies", "ic_readings",
    "DesignResult", "controller_from_params", "loop_shape",
    "plot_nichols", "plot_eta",
    "chapter_plant", "chapter_weights", "chapter_controllers", "run_example",
]
