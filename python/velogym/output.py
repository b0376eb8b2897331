"""Output files and interruption for the ``velogym`` command line.

Every command follows the same rules (issue 10):

| rule | how |
| --- | --- |
| an output never overwrites an input | :func:`check_files` / :func:`check_folder` compare resolved paths (``os.path.realpath`` and ``samefile``) with the inputs and with each other before anything is computed; a folder output that would be replaced must hold no input and, anywhere in its tree, nothing but files of the command (``owned`` patterns, :func:`foreign_entries`) |
| nothing else is deleted | :func:`atomic_folder` checks the folder it replaces again at the swap: one into which anything else was saved meanwhile is moved back and refused; of the replaced folder only the owned entries are deleted; a link to a folder is followed |
| regular files are replaced atomically | :class:`OutputSet` writes each file into a private temporary folder next to its target (``.<name>.tmp-XXXX/<name>``) and renames it into place only when **every** output of the command is complete: a failed plot leaves no CSV |
| pipes, devices and ``-`` are written directly | a FIFO, ``/dev/stdout``, ``/dev/null`` (anything that is not a regular file, or resolves into ``/proc``) is opened and written, never renamed over; ``-`` (or a path that is the process's stdout) is stdout, and the command's summary then goes to stderr |
| the user's umask | created files get ``0o666 & ~umask``, folders ``0o777 & ~umask`` |
| messages name the user's paths | errors say ``--out trace.csv: ...``, never a temporary name |
| SIGINT / SIGTERM | :func:`~velogym.interrupts.handle_signals` turns both into :class:`~velogym.interrupts.Interrupted` in the main thread; long calls into the core and users' policies run in a worker thread (:func:`~velogym.interrupts.run_in_worker`, :class:`~velogym.interrupts.Worker`; :func:`~velogym.interrupts.run_with_timeout` gives up after a bound) so the main thread notices a signal within 50 ms whatever the worker is doing; temporaries are removed and the process exits 130 / 143 with one line on stderr (:func:`~velogym.interrupts.exit_interrupted`, :func:`~velogym.interrupts.exit_now`, which leaves a stuck worker behind) |

The interruption lives in :mod:`velogym.interrupts`, which keeps the registry
of temporaries that the output files register; its names are re-exported
here, where the commands reach them.
"""

from __future__ import annotations

import contextlib
import fnmatch
import os
import shutil
import stat
import sys
import tempfile
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import BinaryIO, TypeVar

from velogym.interrupts import (
    POLL_S,
    Interrupted,
    Worker,
    _forget,
    _register,
    _remove_tree,
    _temporaries,
    critical,
    exit_interrupted,
    exit_now,
    handle_signals,
    on_interrupt,
    remove_temporaries,
    run_in_worker,
    run_with_timeout,
)

#: The output files' names, and the interruption's (:mod:`velogym.interrupts`).
__all__ = [
    "POLL_S",
    "Interrupted",
    "OutputError",
    "OutputSet",
    "Worker",
    "atomic_folder",
    "check_files",
    "check_folder",
    "critical",
    "exit_interrupted",
    "exit_now",
    "foreign_entries",
    "handle_signals",
    "on_interrupt",
    "remove_temporaries",
    "run_in_worker",
    "run_with_timeout",
    "umask",
]

T = TypeVar("T")

#: Infix of the temporary folders next to an output (``.<name>.tmp-XXXX``).
TMP_INFIX = ".tmp-"

STDOUT = "-"


def _why(err: OSError) -> str:
    return err.strerror or str(err)


class OutputError(ValueError):
    """An output path that cannot be used (it is an input, a folder, ...)."""


# ---------------------------------------------------------------------------
# umask


def _read_umask() -> int:
    try:  # Linux >= 4.7: no window in which the umask is 0
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o077)
    os.umask(mask)
    return mask


def umask() -> int:
    """The process's umask (from /proc on Linux: never changed to read it)."""
    return _read_umask()


def file_mode() -> int:
    return 0o666 & ~umask()


def folder_mode() -> int:
    return 0o777 & ~umask()


# ---------------------------------------------------------------------------
# checks


def _same(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> bool:
    try:
        if os.path.samefile(a, b):
            return True
    except OSError:
        pass
    return os.path.realpath(a) == os.path.realpath(b)


def _inside(path: str | os.PathLike[str], folder: str | os.PathLike[str]) -> bool:
    p, f = os.path.realpath(path), os.path.realpath(folder)
    return p == f or p.startswith(f.rstrip(os.sep) + os.sep)


def is_stdout(path: str | os.PathLike[str]) -> bool:
    """``-``, or a path that is the same file as this process's stdout."""
    if os.fspath(path) == STDOUT:
        return True
    try:
        st, out = os.stat(path), os.fstat(sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        return False
    return (st.st_dev, st.st_ino) == (out.st_dev, out.st_ino)


def _is_stream(path: str | os.PathLike[str]) -> bool:
    """Written directly: not a regular file (a pipe, a device, a socket), or
    resolving into /proc (``/dev/stdout`` and the like)."""
    if os.path.realpath(path).startswith("/proc/"):
        return True
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return False
    return not stat.S_ISREG(mode) and not stat.S_ISDIR(mode)


def check_files(
    outputs: Sequence[tuple[str, str | os.PathLike[str] | None]],
    inputs: Iterable[tuple[str, str | os.PathLike[str] | None]] = (),
) -> None:
    """Raise :class:`OutputError` when an output file resolves to an input,
    to another output or to a folder. ``outputs`` and ``inputs`` are
    ``(label, path)`` pairs (``None`` paths are skipped)."""
    outs = [(label, p) for label, p in outputs if p is not None]
    ins = [(label, p) for label, p in inputs if p is not None]
    for label, p in outs:
        if os.fspath(p) == "":
            raise OutputError(f"{label}: give a file name")
        if os.fspath(p) == STDOUT:
            continue
        for in_label, q in ins:
            if os.path.lexists(q) and _same(p, q):
                raise OutputError(f"{label} {p} is the input {in_label} {q}; refusing to "
                                  "overwrite it (give another output path)")  # fmt: skip
        if os.path.isdir(p):
            raise OutputError(f"{label} {p} is a folder; give a file path")
    for i, (label, p) in enumerate(outs):
        for label2, q in outs[i + 1 :]:
            both_stdout = is_stdout(p) and is_stdout(q)
            if both_stdout or (not is_stdout(p) and not is_stdout(q) and _same(p, q)):
                raise OutputError(f"{label} {p} and {label2} {q} are the same file; give two "
                                  "different paths")  # fmt: skip


def _matches(parts: tuple[str, ...], is_dir: bool, pattern: str) -> bool:
    """Whether the relative path ``parts`` (a folder if ``is_dir``) matches
    ``pattern``: ``/``-separated glob parts, a trailing ``/`` for a folder."""
    wanted = pattern.rstrip("/").split("/")
    return (pattern.endswith("/") == is_dir and len(wanted) == len(parts)
            and all(fnmatch.fnmatchcase(p, w) for p, w in zip(parts, wanted, strict=True)))  # fmt: skip


def foreign_entries(folder: str | os.PathLike[str], owned: Sequence[str]) -> list[str]:
    """The entries anywhere below ``folder`` (``/``-separated, relative) that
    match none of the ``owned`` patterns (``/``-separated glob parts, a trailing
    ``/`` for a folder); links are entries of their own, never followed."""
    foreign: list[str] = []

    def walk(path: str, parts: tuple[str, ...]) -> None:
        with os.scandir(path) as entries:
            for entry in sorted(entries, key=lambda e: e.name):
                here = (*parts, entry.name)
                is_dir = entry.is_dir(follow_symlinks=False)
                if not any(_matches(here, is_dir, p) for p in owned):
                    foreign.append("/".join(here) + ("/" if is_dir else ""))
                elif is_dir:
                    walk(entry.path, here)

    walk(os.fspath(folder), ())
    return foreign


def _listed(names: Sequence[str]) -> str:
    return ", ".join(names[:3]) + (", ..." if len(names) > 3 else "")


def _file_above(path: Path) -> Path | None:
    """The nearest existing ancestor of ``path`` that is not a folder, if any."""
    for parent in path.absolute().parents:
        if os.path.lexists(parent):
            return None if parent.is_dir() else parent
    return None


def check_folder(
    label: str,
    out: str | os.PathLike[str],
    inputs: Iterable[tuple[str, str | os.PathLike[str] | None]] = (),
    *,
    owned: Sequence[str] | None = None,
    command: str = "velogym",
) -> Path:
    """Check an output folder that will be replaced as a whole: it must not
    be (or hold, or lie above) an input, not be an existing non-folder nor
    lie under a file, and, if it exists, hold nothing anywhere in its tree
    but entries matching the ``owned`` patterns (files a previous run of the
    command wrote, see :func:`foreign_entries`), so that ``--out ~`` or
    ``--out src`` never deletes anything else. :func:`atomic_folder` checks
    again when it swaps. A link to a folder is followed (the folder it
    names is the output)."""
    text = os.fspath(out)
    path = Path(os.path.realpath(out)) if text else Path(text)
    if not text or Path(text).name in ("", ".", "..") or os.path.realpath(path) == os.sep:
        raise OutputError(f"{label} {text!s}: give a folder name (the folder is replaced as a "
                          "whole)")  # fmt: skip
    above = _file_above(path)
    if above is not None:
        raise OutputError(f"{label} {text}: {above} is a file, not a folder")
    if path.exists() and not path.is_dir():
        raise OutputError(f"{label} {text} exists and is not a folder")
    if path.is_relative_to("/proc") or path.is_relative_to("/sys"):
        raise OutputError(f"{label} {text}: give a folder outside /proc and /sys")
    if _inside(Path.cwd(), path):
        raise OutputError(f"{label} {text} holds the current folder; give a folder of its own")
    for in_label, q in inputs:
        if q is None or not os.path.lexists(q):
            continue
        if _inside(q, path):
            raise OutputError(f"{label} {text} holds the input {in_label} {q}, and the folder "
                              "is replaced as a whole; give another output folder")  # fmt: skip
    if path.is_dir() and owned is not None:
        foreign = foreign_entries(path, owned)
        if foreign:
            raise OutputError(f"{label} {text} holds files that {command} does not write "
                              f"({_listed(foreign)}) and would be replaced as a whole; give a "
                              "new or empty folder, or a previous output folder")  # fmt: skip
    return path


# ---------------------------------------------------------------------------
# files


class _Target:
    def __init__(self, label: str, path: str | os.PathLike[str]) -> None:
        self.label = label
        self.path = os.fspath(path)
        self.stdout = is_stdout(self.path)
        self.stream = not self.stdout and _is_stream(self.path)
        name = "stdout" if self.path == STDOUT else (Path(self.path).name or "out")
        if self.stdout or self.stream:
            where = None  # the system's temporary folder
        else:
            # the folder of the resolved path: a symlinked output is written through
            where = os.path.dirname(os.path.realpath(self.path)) or "."
        try:
            self.tmpdir = tempfile.mkdtemp(dir=where, prefix=f".{name[:64]}{TMP_INFIX}")
        except OSError as err:
            folder = os.path.dirname(self.path) or "."
            raise type(err)(f"{label} {self.path}: cannot write in {folder}: "
                          f"{_why(err)}") from None  # fmt: skip
        _register(self.tmpdir)
        self.tmp = os.path.join(self.tmpdir, name)

    def final(self) -> str:
        return os.path.realpath(self.path)

    def stream_out(self) -> None:
        """Copy the temporary file to stdout or the pipe / device."""
        with open(self.tmp, "rb") as src:
            if self.stdout:
                sys.stdout.flush()
                dst: BinaryIO = sys.stdout.buffer
                shutil.copyfileobj(src, dst, 1 << 20)
                dst.flush()
            else:
                with open(self.path, "wb") as dst:
                    shutil.copyfileobj(src, dst, 1 << 20)

    def discard(self) -> None:
        _remove_tree(self.tmpdir)


class OutputSet:
    """The output files of one command, written all or nothing.

    ``add(label, path)`` returns the temporary path to write the output to
    (its file name is the target's, so matplotlib picks the format from it);
    :meth:`commit` moves every output into place once all were written;
    leaving the ``with`` block without a commit (an error, a signal) removes
    every temporary and leaves the targets untouched::

        with OutputSet() as outs:
            csv = outs.add("--out", args.out)
            png = outs.add("--plot", args.plot)
            ...  # write csv and png
            outs.commit()
    """

    def __init__(self) -> None:
        self._targets: list[_Target] = []
        self.committed = False

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, *exc: object) -> None:
        for t in self._targets:
            t.discard()

    def add(self, label: str, path: str | os.PathLike[str]) -> Path:
        target = _Target(label, path)
        self._targets.append(target)
        return Path(target.tmp)

    @property
    def to_stdout(self) -> bool:
        """Whether an output goes to stdout (print summaries to stderr then)."""
        return any(t.stdout for t in self._targets)

    def commit(self) -> None:
        """Streams first (a pipe that fails cancels everything), then renames."""
        for t in self._targets:
            if not os.path.isfile(t.tmp):
                raise OSError(f"{t.label} {t.path}: nothing was written")
        for t in self._targets:
            if t.stdout or t.stream:
                try:
                    t.stream_out()
                except BrokenPipeError:
                    raise
                except OSError as err:
                    raise type(err)(f"{t.label} {t.path}: cannot write: "
                                  f"{_why(err)}") from None  # fmt: skip
        with critical():
            for t in self._targets:
                if t.stdout or t.stream:
                    continue
                try:
                    os.chmod(t.tmp, file_mode())
                    os.replace(t.tmp, t.final())
                except OSError as err:
                    raise type(err)(f"{t.label} {t.path}: cannot write: "
                                  f"{_why(err)}") from None  # fmt: skip
            self.committed = True


# ---------------------------------------------------------------------------
# folders


@contextlib.contextmanager
def atomic_folder(
    label: str, out: str | os.PathLike[str], owned: Sequence[str] | None = None
) -> Iterator[Path]:
    """Yield a temporary folder next to ``out`` (created with its parents; a
    link is followed: the folder it names is replaced); when the block ends
    normally it replaces ``out``. An existing ``out`` is moved aside and
    checked again (with ``owned``, see :func:`check_folder`): if anything
    the command does not write appeared in it meanwhile, it is moved back
    and :class:`OutputError` raised; else the new folder goes in, and of the
    old one only the ``owned`` entries are deleted. An exception or a signal
    removes the temporary folder and leaves ``out`` as it was."""
    shown = os.fspath(out)
    out = Path(os.path.realpath(out))
    # Created and registered with signals held: a signal arriving between the two would
    # leave a folder that no cleanup knows of.
    with critical():
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
            tmp = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name[:64]}{TMP_INFIX}"))
        except OSError as err:
            raise OutputError(f"{label} {shown}: cannot create it: {_why(err)}") from None
        _register(tmp)
    try:
        os.chmod(tmp, folder_mode())
        yield tmp
        with critical():
            old = _move_aside(label, shown, out, owned)
            try:
                os.rename(tmp, out)
            except OSError as err:
                if old is not None:
                    os.rename(old, out)
                    _forget(old)
                raise OutputError(f"{label} {shown}: cannot replace it: {_why(err)}") from None
            _forget(tmp)
        if old is not None:
            _remove_owned(old, owned)
    finally:
        if os.path.lexists(tmp) and os.fspath(tmp) in _temporaries:
            _remove_tree(tmp)


def _move_aside(label: str, shown: str, out: Path, owned: Sequence[str] | None) -> Path | None:
    """Rename an existing ``out`` to a hidden name beside it (None if there
    is none); one that now holds entries not ``owned`` is moved back and
    refused."""
    if not os.path.lexists(out):
        return None
    old = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name[:64]}.old-"))
    os.rmdir(old)
    try:
        os.rename(out, old)
    except OSError as err:
        raise OutputError(f"{label} {shown}: cannot replace it: {_why(err)}") from None
    _register(old)
    foreign = [] if owned is None else foreign_entries(old, owned)
    if foreign:
        os.rename(old, out)
        _forget(old)
        raise OutputError(f"{label} {shown}: while the command ran, files it does not write "
                          f"appeared in it ({_listed(foreign)}); it was left as it was (move "
                          "them away and run again)")  # fmt: skip
    return old


def _remove_owned(old: Path, owned: Sequence[str] | None) -> None:
    """Delete a replaced folder: with ``owned``, only its matching entries
    (bottom-up; a folder that is not empty then stays, and with it
    whatever it holds)."""
    if owned is None:
        _remove_tree(old)
        return
    for root, dirs, files in os.walk(old, topdown=False):
        parts = Path(root).relative_to(old).parts
        for name in files + [d for d in dirs if os.path.islink(os.path.join(root, d))]:
            if any(_matches((*parts, name), False, p) for p in owned):
                with contextlib.suppress(OSError):
                    os.unlink(os.path.join(root, name))
        for name in dirs:
            if any(_matches((*parts, name), True, p) for p in owned):
                with contextlib.suppress(OSError):
                    os.rmdir(os.path.join(root, name))
    with contextlib.suppress(OSError):
        os.rmdir(old)
    _forget(old)
