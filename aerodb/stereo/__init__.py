"""The stereo pipeline of the MiRo rig, one subpackage per stage, in the order data flows.

=================  =====================================================================
subpackage         step
=================  =====================================================================
``geometry``       rotations (the Euler sequence), camera model (Eqs 1–6), triangulation
                   (Eqs 7–11), image features
``calibration``    targets, checkerboard corners, calibration (§2.2.3), the calibration file
``recordings``     recordings of every format behind one interface, :func:`open_recording`
``tracking``       marker detection, correspondence, tracking, the chunked pipeline
``attitude``       marker layout, pose fit and tare, the attitude table, its figures
``synthetic``      ray tracer, sprite renderer, synthetic recipes of MiRo tests
=================  =====================================================================

:mod:`.executors` runs frame work through a :class:`concurrent.futures.Executor`
(a process pool or a ``dask.distributed`` client) for tracking and rendering.
The most used names are importable from here; the rest from their subpackage.
Nothing is imported until used.
"""

from aerodb._lazy import attach

__getattr__, __dir__, __all__ = attach(
    __name__,
    {
        "geometry": ["Camera", "triangulate", "euler_to_matrix", "matrix_to_euler"],
        "calibration": [
            "Calibration",
            "calibrate_board",
            "calibrate_cube",
            "calibrate_stereo",
            "load_calibration",
            "save_calibration",
        ],
        "recordings": ["Recording", "RecordingPair", "open_recording"],
        "tracking": ["TrackerConfig", "track"],
        "attitude": [
            "MarkerLayout",
            "TunnelFrame",
            "attitude_table",
            "read_attitude",
            "read_layout",
            "tare",
            "write_attitude",
        ],
        "synthetic": ["SyntheticRecipe", "render_recipe"],
        "executors": [],
    },
)
