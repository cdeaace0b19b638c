"""Runs ``edmps-drake`` in-process for the CLI tests: (exit code, stdout, stderr)."""

import contextlib
import io

from edmps_drake.cli import main


def run(*argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(argv))
        except SystemExit as exit_:
            code = exit_.code
    return code, out.getvalue(), err.getvalue()
