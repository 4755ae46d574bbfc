"""Geometry of the stereo rig: rotations and the one Euler sequence, the pinhole camera (Eqs 1–6),
triangulation (Eqs 7–11) and the image features (Harris corners, sub-pixel refinement,
homographies) that calibration and tracking share.

Modules: :mod:`.rotations`, :mod:`.camera`, :mod:`.triangulation`, :mod:`.features`.
Every public name is importable from this package; submodules load on first use
(:mod:`aerodb._lazy`).
"""

from aerodb._lazy import attach

__getattr__, __dir__, __all__ = attach(
    __name__,
    {
        "rotations": [
            "EULER_SEQUENCE",
            "euler_to_matrix",
            "matrix_to_euler",
            "matrix_to_rotvec",
            "mean_rotation",
            "rotvec_to_matrix",
        ],
        "camera": [
            "DISTORTION_NAMES",
            "Camera",
            "DistortionModel",
            "distort",
            "distortion_mask",
            "undistort",
        ],
        "triangulation": [
            "Triangulation",
            "TriangulationMethod",
            "triangulate",
        ],
        "features": [
            "apply_homography",
            "as_image",
            "harris_corners",
            "harris_response",
            "homography",
            "is_x_junction",
            "refine_corners",
            "refine_windows",
            "sample_bilinear",
            "x_junction_mask",
        ],
    },
)
