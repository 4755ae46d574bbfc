"""Marker tracking (paper §4.5): detection (Gaussian dots, Secchi X-junctions; the compiled
kernel), stereo and layout correspondence, tracking through blocks of frames, and the
pipeline that runs chunks of frames through an executor to an attitude table.

Modules: :mod:`.detect`, :mod:`.correspond`, :mod:`.chunk`, :mod:`.pipeline`.
Every public name is importable from this package; submodules load on first use
(:mod:`aerodb._lazy`).
"""

from aerodb._lazy import attach

__getattr__, __dir__, __all__ = attach(
    __name__,
    {
        "detect": [
            "DetectorConfig",
            "Detections",
            "MarkerKind",
            "detect_in_windows",
            "detect_markers",
            "extract_windows",
            "fit_gaussian_windows",
            "refine_secchi_windows",
        ],
        "correspond": [
            "LayoutMatch",
            "StereoCandidates",
            "match_layout",
            "rotation_angle",
            "stereo_candidates",
        ],
        "chunk": [
            "ChunkTrack",
            "MarkerFlag",
            "TrackFlag",
            "TrackerConfig",
            "marker_radius_px",
            "track_chunk",
        ],
        "pipeline": [
            "MarkerTrack",
            "TrackResult",
            "chunk_ranges",
            "marker_table",
            "track",
        ],
    },
)
