"""gnc_slosh.plotting: figures of analysis results; each function returns the artists it drew.

The functions are imported on first use (PEP 562), so that importing one plotting module does
not load the others (some import ``matplotlib.pyplot``).
"""

from .._lazy import lazy_attributes

#: Public names imported lazily: name -> module.
_LAZY = {
    **dict.fromkeys(["danger_zone_plot", "slosh_frequency_plot", "frequency_ratio_plot",
                     "danger_zone_figures"], "gnc_slosh.plotting.danger_zone"),
    **dict.fromkeys(["margins_plot", "margins_figures"], "gnc_slosh.plotting.margins"),
    **dict.fromkeys(["nichols_plot", "bode_plot", "nyquist_plot"], "gnc_slosh.plotting.nichols"),
    "simulation_plot": "gnc_slosh.plotting.simulation",
    **dict.fromkeys(["hydroelastic_sweep_plot", "coupling_strength_plot",
                     "hydroelastic_mode_plot"], "gnc_slosh.plotting.hydroelastic"),
}

__all__ = list(_LAZY)


__getattr__, __dir__ = lazy_attributes(__name__, _LAZY, globals())
