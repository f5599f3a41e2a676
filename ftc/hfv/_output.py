"""Output directories of the command line: checked first, written whole.

`prepare` checks ``--out`` before any work: an existing file, a directory
that cannot be created or written, an existing non-empty directory
(refused unless ``force``; with ``force`` only a directory that holds this
tool's outputs is replaced) and a directory holding another command's
output are refused with an `OutputError` whose one-line message names the
directory.  `Staging` then writes every file into a temporary sibling
directory and moves it into place at the end, so a failure leaves the
previous results intact and never a half-written set.

Examples
--------
>>> import tempfile, pathlib
>>> root = pathlib.Path(tempfile.mkdtemp())
>>> out = prepare(root / 'res', 'design', force=False)
>>> with Staging(out, 'design') as tmp:
...     _ = (tmp / 'results.json').write_text('{}')
>>> sorted(p.name for p in out.iterdir())
['.fuzzyftc.json', 'results.json']
>>> prepare(out, 'run', force=True)
Traceback (most recent call last):
...
ftc.hfv._output.OutputError: --out ...res holds the output of 'design'; \
a 'run' there would mix the two: use another directory
"""

import json
import os
import shutil
import tempfile
from pathlib import Path

__all__ = ['OutputError', 'prepare', 'Staging', 'MARKER']

#: The file that says which command wrote a directory.
MARKER = '.fuzzyftc.json'

#: Files this tool writes (for directories written before the marker).
_OURS = ('results.json', 'report.html', 'report.txt', 'mdf.json')


class OutputError(Exception):
    """A user error about ``--out``: one line, exit code 2."""


def _kind(out):
    try:
        return json.loads((out / MARKER).read_text()).get('command')
    except (OSError, ValueError, AttributeError):
        return None


def _ours(entries):
    return all(p.name in _OURS or p.suffix == '.png' or p.name == MARKER
               for p in entries)


def _creatable(out):
    """The nearest existing ancestor of `out`, checked to be a writable
    directory."""
    parent = out.parent
    while not parent.exists():
        if parent == parent.parent:
            break
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"--out {out} cannot be created: {parent} is a "
                          f"file, not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"--out {out} cannot be created: {parent} is not "
                          f"writable")
    return parent


def prepare(out, command, force=False):
    """Check an output directory before any work.

    Parameters
    ----------
    out : str or path-like
        The ``--out`` directory.
    command : str
        The command that will write it (``'run'``, ``'design'``).
    force : bool, optional
        Replace an existing non-empty directory that holds this tool's
        outputs.

    Returns
    -------
    pathlib.Path
        The directory (absolute).

    Raises
    ------
    OutputError
        Naming the directory and what is wrong with it.
    """
    out = Path(out).expanduser().absolute()
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {out} is an existing file, not a "
                          f"directory")
    if out.is_dir():
        entries = list(out.iterdir())
        kind = _kind(out)
        if kind is not None and kind != command:
            raise OutputError(
                f"--out {out} holds the output of '{kind}'; a '{command}' "
                f"there would mix the two: use another directory")
        if entries and not force:
            raise OutputError(
                f"--out {out} is not empty ({len(entries)} entries); use "
                f"--force to replace its contents, or another directory")
        if entries and kind is None and not _ours(entries):
            stranger = next(p.name for p in entries
                            if not _ours([p]))
            raise OutputError(
                f"--out {out} holds files this tool did not write (such as "
                f"{stranger!r}); refusing to replace it, even with --force")
    _creatable(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        probe = tempfile.mkdtemp(prefix=f".{out.name}.probe-",
                                 dir=out.parent)
        os.rmdir(probe)
    except OSError as exc:
        raise OutputError(f"--out {out} cannot be created or written "
                          f"({exc.strerror or exc})") from None
    return out


class Staging:
    """Write into a temporary sibling of `out`; move it into place on
    success, remove it on failure (the previous `out` stays intact).

    Parameters
    ----------
    out : pathlib.Path
        A directory checked by `prepare`.
    command : str
        Recorded in the directory's marker file.
    info : dict, optional
        More entries for the marker.
    """

    def __init__(self, out, command, info=None):
        self.out, self.command = Path(out), command
        self.info = dict(info or {})
        self.tmp = None

    def __enter__(self):
        try:
            self.tmp = Path(tempfile.mkdtemp(prefix=f".{self.out.name}.tmp-",
                                             dir=self.out.parent))
        except OSError as exc:
            raise OutputError(f"--out {self.out} cannot be written "
                              f"({exc.strerror or exc})") from None
        return self.tmp

    def __exit__(self, kind, exc, tb):
        if kind is not None:
            shutil.rmtree(self.tmp, ignore_errors=True)
            return False
        try:
            (self.tmp / MARKER).write_text(json.dumps(
                dict(command=self.command, **self.info), indent=1))
            self._swap()
        except OSError as err:
            shutil.rmtree(self.tmp, ignore_errors=True)
            raise OutputError(f"--out {self.out} could not be put in place "
                              f"({err.strerror or err}); the previous "
                              f"contents are unchanged") from None
        return False

    def _swap(self):
        old = None
        if self.out.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{self.out.name}.old-",
                                        dir=self.out.parent))
            os.rmdir(old)
            self.out.rename(old)
        try:
            self.tmp.rename(self.out)
        except OSError:
            if old is not None:
                old.rename(self.out)
            raise
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
