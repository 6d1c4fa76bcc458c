"""Offline baker: footage in, one asset file out (paper sections 2 to 3.2).

``peopletex.bake(footage, out, **options)`` runs the whole bake; it is this
package itself, made callable, so that the name means the same thing whether
or not a submodule such as ``peopletex.bake.pipeline`` was imported first.
"""

import sys
import types


class _BakePackage(types.ModuleType):
    def __call__(self, footage, out, **options):
        """Bake footage of a person into an asset file: :func:`peopletex.bake.pipeline.bake`."""
        from .pipeline import bake

        return bake(footage, out, **options)


sys.modules[__name__].__class__ = _BakePackage
