"""cadforge: open generator of code-native multimodal CAD datasets on OpenCASCADE."""

__version__ = "0.1.0"
