"""Attitude of the model: the marker layout, the rigid-body pose fit and the tunnel axes
(tare), the attitude table (built from arrays, read and written), and its figures
(paper Figs 16–20).

Modules: :mod:`.layout`, :mod:`.pose`, :mod:`.table`, :mod:`.plots`.
Every public name is importable from this package; submodules load on first use
(:mod:`aerodb._lazy`).
"""

from aerodb._lazy import attach

__getattr__, __dir__, __all__ = attach(
    __name__,
    {
        "layout": [
            "MARKER_KINDS",
            "MarkerLayout",
            "format_layout",
            "layout_from_mapping",
            "parse_layout",
            "read_layout",
            "revolution_layout",
            "write_layout",
        ],
        "pose": [
            "AngularPolar",
            "PoseFit",
            "PoseFlag",
            "TunnelFrame",
            "aerodynamic_angles",
            "angular_polar",
            "fit_pose",
            "kabsch",
            "total_angle",
        ],
        "table": [
            "ATTITUDE_COLUMNS",
            "CONVENTIONS",
            "METADATA_KEY",
            "attitude_table",
            "check_attitude_table",
            "check_times",
            "pose_fit_table",
            "read_attitude",
            "read_table",
            "table_digest",
            "table_rotations",
            "tare",
            "write_attitude",
        ],
        "plots": [
            "FIGURE_FORMATS",
            "attitude_figures",
            "plot_angular_polar",
            "plot_centre_position",
            "plot_euler_angles",
            "plot_pitch",
            "save_figure",
        ],
    },
)
