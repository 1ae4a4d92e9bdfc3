"""Presentation: figures of the drive. Nothing here computes physics; it draws library results."""

from swingdrive.plot.drawing import plot_drive, plot_profiles, save_figure

__all__ = ["plot_drive", "plot_profiles", "save_figure"]
