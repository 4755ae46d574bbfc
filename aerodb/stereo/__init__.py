"""The bundled stereo pipeline of the MiRo rig: cameras, calibration, triangulation, tracking."""

__all__: list[str] = []
