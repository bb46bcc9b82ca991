"""Exporters and measures of a built solid: STEP, tessellation, point cloud, views, B-Rep records."""
