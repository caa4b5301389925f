"""cosim/stop_signals.py in a process of its own (signal handlers are per process)."""
import signal
import subprocess
import sys
import textwrap

from tests.conftest import ROOT


def run_python(code: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", f"import sys; sys.path.insert(0, {str(ROOT)!r})\n"
                           + textwrap.dedent(code)], capture_output=True, text=True, timeout=60, **kw)


def test_sigterm_raises_keyboard_interrupt_with_its_status():
    p = run_python("""
        import os, signal
        from cosim import stop_signals
        stop_signals.install()
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            signal.pause()                 # not reached: the handler raises at once
        except KeyboardInterrupt:
            print(stop_signals.reason(), stop_signals.exit_status())
    """)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "terminated (SIGTERM) 143"


def test_ctrl_c_keeps_its_status_and_message():
    p = run_python("""
        import os, signal
        from cosim import stop_signals
        stop_signals.install()
        try:
            os.kill(os.getpid(), signal.SIGINT)
            signal.pause()
        except KeyboardInterrupt:
            print(stop_signals.reason(), stop_signals.exit_status())
    """)
    assert p.stdout.strip() == "interrupted 130", p.stderr


def test_held_defers_sigterm_to_the_end_of_the_block():
    p = run_python("""
        import os, signal
        from cosim import stop_signals
        stop_signals.install()
        steps = []
        try:
            with stop_signals.held():
                os.kill(os.getpid(), signal.SIGTERM)
                steps.append("after the signal")     # the block finishes first
        except KeyboardInterrupt:
            steps.append("stopped")
        print(steps, stop_signals.exit_status())
    """)
    assert p.stdout.strip() == "['after the signal', 'stopped'] 143", p.stderr


def test_a_signal_the_parent_ignores_stays_ignored():
    # a job started with `&` from a script ignores SIGINT: install() must not undo that
    p = run_python("""
        import os, signal
        from cosim import stop_signals
        stop_signals.install()
        os.kill(os.getpid(), signal.SIGINT)
        print("still running", signal.getsignal(signal.SIGINT) is signal.SIG_IGN)
    """, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    assert p.stdout.strip() == "still running True", p.stderr
