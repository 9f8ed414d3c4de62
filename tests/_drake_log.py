"""Capturing Drake's log in tests (e.g. to check a model parses without warnings)."""

import logging
from contextlib import contextmanager


@contextmanager
def drake_log_records(level=logging.WARNING):
    """Collects what Drake logs (pydrake forwards its C++ log to the "drake" logger)."""
    records = []

    class _Collect(logging.Handler):
        def emit(self, record):
            records.append(record)

    handler = _Collect(level)
    logger = logging.getLogger("drake")
    logger.addHandler(handler)
    try:
        yield records
    finally:
        logger.removeHandler(handler)
