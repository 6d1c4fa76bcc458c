"""Demos and the embedded sample footage."""
