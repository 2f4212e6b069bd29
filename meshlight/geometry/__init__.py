"""Geometry: spheres, subdivision, normals, quality, simplification, silhouettes."""
