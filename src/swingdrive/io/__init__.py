"""Input and output: manufacturing exports of the profiles (CSV, DXF, SVG).

Reading configuration files lives in :mod:`swingdrive.config`.
"""

from swingdrive.io.export import EXPORT_FORMATS, export_profiles, write_csv, write_dxf, write_svg

__all__ = ["EXPORT_FORMATS", "export_profiles", "write_csv", "write_dxf", "write_svg"]
