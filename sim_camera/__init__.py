"""Synthetic eyes: scene geometry, a pinhole projector, mono and stereo images, streaming."""
