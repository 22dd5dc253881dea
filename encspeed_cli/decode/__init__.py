"""Decoders of several lines into signed events: quadrature, step/direction, Gray code."""
