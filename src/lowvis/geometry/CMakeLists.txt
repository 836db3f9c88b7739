# lowvis_geometry: written by its owner (see docs/conventions.md).
