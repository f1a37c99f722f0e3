"""Model variants shipped with mgtool, installed as ``mgtool.models``.

Each module defines ``NAME``, ``PARAMETERS`` and ``build() -> HybridModel``.
"""
