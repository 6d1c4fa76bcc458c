"""Offline baker: footage in, one asset file out (paper sections 2 to 3.2)."""
