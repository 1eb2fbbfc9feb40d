"""Child processes the tests signal, started as a terminal starts them."""

import signal

SIGNALS = (signal.SIGINT, signal.SIGHUP, signal.SIGTERM)


def default_signals() -> None:
    """`preexec_fn` for a child the test signals: the default actions of SIGINT, SIGHUP and
    SIGTERM, whatever the test runner inherited (a suite started in the background has SIGINT
    ignored, one under nohup SIGHUP too, and children keep what they inherit)."""
    for signum in SIGNALS:
        signal.signal(signum, signal.SIG_DFL)
