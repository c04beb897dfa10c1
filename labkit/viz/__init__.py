"""Pictures: meshcat 3D views and matplotlib figures (fallbacks for exported reports)."""

from labkit.viz.mpl import joint_positions, plot_arm

__all__ = ["plot_arm", "joint_positions"]
