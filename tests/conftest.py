"""Test session setup: one BLAS thread (the suite is many small problems; on a shared
2-core machine threaded BLAS makes them slower, not faster)."""

try:
    from threadpoolctl import threadpool_limits

    _limits = threadpool_limits(1)
except ImportError:  # pragma: no cover - the test extra installs threadpoolctl
    pass
