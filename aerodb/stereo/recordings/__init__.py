"""Camera recordings: one lazy, frame-indexed :class:`Recording` for every format, camera pairs,
the format registry (:func:`open_recording`), Photron MRAW, image sequences and multi-page
TIFF, and still images (one decoder).

Modules: :mod:`.base`, :mod:`.registry`, :mod:`.mraw`, :mod:`.imageseq`, :mod:`.images`.
Every public name is importable from this package; submodules load on first use
(:mod:`aerodb._lazy`).
"""

from aerodb._lazy import attach

__getattr__, __dir__, __all__ = attach(
    __name__,
    {
        "base": [
            "Recording",
            "RecordingInfo",
            "RecordingPair",
        ],
        "registry": [
            "RecordingFormat",
            "available_recording_formats",
            "open_recording",
            "recording_format",
        ],
        "mraw": [
            "SUPPORTED_BIT_DEPTHS",
            "MrawFiles",
            "MrawRecording",
            "PhotronHeader",
            "pack_12bit",
            "parse_cih",
            "parse_cihx",
            "read_photron_header",
            "unpack_12bit",
            "write_mraw",
        ],
        "imageseq": [
            "IMAGE_EXTENSIONS",
            "ImageSequence",
            "MultiPageTiff",
            "natural_key",
            "write_image_sequence",
            "write_multipage_tiff",
        ],
        "images": [
            "decode_image",
            "needs_codec",
            "pillow_pages",
            "read_image",
            "write_image",
        ],
    },
)
