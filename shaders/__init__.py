"""GLSL shader files, loaded with importlib.resources."""
