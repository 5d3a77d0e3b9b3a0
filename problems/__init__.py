"""Solve scripts, one per task. Each module defines NAME, DESCRIPTION and run(out_dir, **options).

Discovered by :func:`occtrl.problems.discover`; run with ``occtrl run NAME``.
"""
