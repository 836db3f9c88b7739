# lowvis_vp: written by its owner (see docs/conventions.md).
