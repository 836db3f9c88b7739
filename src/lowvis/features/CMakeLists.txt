# lowvis_features: written by its owner (see docs/conventions.md).
