"""Solve scripts, one per task: each file defines NAME, DESCRIPTION and run(out_dir, **options).

Found by path and loaded by :mod:`occtrl.catalog` (never through ``sys.path``); run with
``occtrl run NAME``. Files starting with ``_`` hold shared helpers (option domains, figures).
This ``__init__`` is not run by the catalog; it lets the tests import the folder as a package.
"""
