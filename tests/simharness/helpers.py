"""What the command tests of the harness share: a command's error message, and a folder held by
another process's lock."""

import contextlib
import subprocess
import sys
import textwrap


def error_of(capsys) -> str:
    """stderr of the last command, checked to be a message, not a traceback."""
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.strip(), err
    return err


@contextlib.contextmanager
def held_lock(out):
    """`out` locked by another process (`simharness.outdir.locked`) while the block runs; the
    process's exit status is checked (0) when it lets go."""
    holder = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import sys
        from simharness.outdir import locked
        with locked({str(out)!r}):
            print("locked", flush=True)
            sys.stdin.readline()
        """)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        yield
    finally:
        holder.communicate("\n", timeout=60)
    assert holder.returncode == 0
