# lowvis_match: written by its owner (see docs/conventions.md).
