"""Infrastructure every package uses: lazy package attributes, atomic writes, compiled-library cache.

Not part of the signal chain: it lives here because :mod:`estimation` is the
bottom layer (``estimation <- kinematics <- hexapod``), so :mod:`kinematics`
and :mod:`hexapod` can use it without an upward import, and it imports
nothing of the project but :mod:`estimation.errors`.

- :mod:`estimation._infra.lazy`: PEP 562 attributes, so ``import hexapod``
  (the command line's ``--help``) does not load the numerical stack.
- :mod:`estimation._infra.atomic`: write a file all or nothing (re-exported
  with the commands' output checks by :mod:`hexapod.io.safe_write`).
- :mod:`estimation._infra.compiled`: compile C source once into a cached
  shared library (the FK Newton step, the scans, the smoother).
"""
