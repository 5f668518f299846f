"""Doctest collection of ``src/``: skip the deprecated shims.

Importing a shim warns (``DeprecationWarning``) and the test configuration
turns warnings into errors; ``tests/test_layout.py`` checks the shims.
"""

collect_ignore = ["tsfmpc/study.py", "tsfmpc/reproduce.py"]
