"""ipywidgets panels for the notebooks. Each panel separates a pure update function (tested without a
kernel) from the widget wiring.

* :func:`pose_panel` (notebook 01): pose the biped by q1, q2, q3;
* :func:`integrator_explorer` (notebook 04): the fixed-step integrators against dt and damping;
* :func:`gain_panel` (notebook 05): the virtual-constraint gains, re-simulated when a slider is released;
* :func:`bipedlab.widgets.vmc_panel.vmc_panel` (notebook 06): the VMC oscillators' parameters;
* :mod:`bipedlab.widgets.nmpc_panel` (notebook 07): the passive drop's contact parameters, a gallery of
  precomputed closed-loop NMPC runs, and the walk's animation (imported from their modules: they need CasADi).

The pictures are drawn on Agg canvases and sent as PNG ``Image`` widgets (no interactive matplotlib backend
needed). The figures are made once; an update moves their artists and redraws only those over a cached
picture of the axes (:mod:`bipedlab.widgets.rendering`), so an update costs tens of milliseconds
(``benchmarks/bench_widgets.py``). The gain and VMC panels have a second view of the same figure
(:mod:`bipedlab.widgets.canvas_view`): the kernel sends the moving artists as pixel coordinates laid out
by matplotlib and the browser draws them over the cached axes; the PNG stays the fallback and the static
figure.
"""
from bipedlab.widgets.gains import GainPanel, gain_panel, gain_view
from bipedlab.widgets.integrators import integrator_explorer, plot_methods
from bipedlab.widgets.pose import PosePanel, pose_panel, pose_readout

__all__ = [
    "GainPanel",
    "PosePanel",
    "gain_panel",
    "gain_view",
    "integrator_explorer",
    "plot_methods",
    "pose_panel",
    "pose_readout",
]
