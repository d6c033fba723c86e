"""Hypothesis profiles for the suite.

``reproducible`` (the default, what CI runs): every ``@given`` test draws the same examples on
every machine and every fresh clone (``derandomize``), so a submission's CI cannot fail on an
example no earlier run drew. ``explore`` draws new random examples on every run, to look for
new failing cases: ``python -m pytest --hypothesis-profile=explore``. Each test keeps its own
``max_examples``, and the tests of the three files that pin ``derandomize=True`` themselves
stay pinned. A case it finds goes into its test as an explicit ``@example``.
"""

from __future__ import annotations

from hypothesis import settings

settings.register_profile("reproducible", derandomize=True, print_blob=True)
settings.register_profile("explore", derandomize=False, print_blob=True)
settings.load_profile("reproducible")
