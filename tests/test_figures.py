"""The figures for slides: what Export PNG draws over the SMC's chattering stays visible."""

from __future__ import annotations

from smc_core import SimConfig, run_controllers
from smc_core.figures import window_axes


def test_export_png_draws_the_smoother_law_above_the_smcs_band_outlined():
    """In the τ and error panels every USOSMO-SMC line is drawn above every SMC line, outlined in
    white, and the SMC's lines are translucent (V7: its τ₂ and τ₃ vanished inside the SMC's band of
    the same colour)."""
    import matplotlib.pyplot as plt

    runs = run_controllers(SimConfig(duration=1.0))
    fig = window_axes([r.log for r in runs], 0.5, 1.0, SimConfig().dt)
    try:
        for ax in (fig.axes[2], fig.axes[3]):
            lines = ax.get_lines()
            smc = [x for x in lines if x.get_linestyle() != "-"]
            usosmo = [x for x in lines if x.get_linestyle() == "-"]
            assert len(smc) == len(usosmo) == 3
            assert min(x.get_zorder() for x in usosmo) > max(x.get_zorder() for x in smc)
            assert all(x.get_path_effects() for x in usosmo)
            assert all((x.get_alpha() or 1.0) < 1.0 for x in smc)
    finally:
        plt.close(fig)
