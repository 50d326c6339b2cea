"""The output files of a command: checked writable before the work, written under temporary names (NAME.part) and
renamed into place when complete, one run at a time per output stem and folder (an advisory lock that the
operating system releases when the process ends, however it ends)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from .errors import InputError

__all__ = ["RunFiles", "out_file", "out_dir"]


class RunFiles:
    """``with RunFiles(folder, stem, option) as files:`` ... ``files.part(name)`` is where to write ``name`` (the
    final path is folder/name); ``files.commit()`` renames every written part into place. Errors are InputErrors
    naming the folder and ``option`` (a file where the folder should be, not writable, another run writing the
    same stem there now)."""

    def __init__(self, folder, stem: str, option: str = "--out-dir"):
        self.folder, self.stem, self.option = Path(folder), stem, option
        self.final: dict[Path, Path] = {}
        self._lock = None

    def _error(self, rule: str) -> InputError:
        return InputError(str(self.folder), self.option, rule)

    def __enter__(self) -> RunFiles:
        d = self.folder
        if d.exists() and not d.is_dir():
            raise self._error("is a file, not a folder")
        try:
            d.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise self._error(f"cannot be created ({e.strerror})") from None
        lock = d / f".{self.stem}.lock"
        try:
            self._lock = open(lock, "a")
        except OSError as e:
            raise self._error(f"is not writable ({e.strerror})") from None
        try:
            import fcntl

            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except ImportError:  # no advisory locks here (not POSIX): the runs are not checked against each other
            pass
        except OSError:
            self._lock.close()
            self._lock = None
            raise self._error(f"another blade-sim run is writing {self.stem}.* there now (lock {lock})") from None
        return self

    def part(self, name: str) -> Path:
        final = self.folder / name
        own = name.startswith(self.stem)  # another run's parts never have this name: it holds this run's stem
        tmp = final.with_name(final.name + (".part" if own else f".{self.stem}.part"))
        self.final[tmp] = final
        return tmp

    def commit(self) -> list[Path]:
        """Rename the parts that were written into place; their final paths."""
        done = []
        for tmp, final in self.final.items():
            if tmp.exists():
                os.replace(tmp, final)
                done.append(final)
        return done

    def __exit__(self, *exc) -> None:
        if self._lock is not None:
            try:
                os.unlink(self._lock.name)
            except OSError:
                pass
            self._lock.close()
            self._lock = None


def out_file(text: str) -> str:
    """An output file's path (argparse type): its folder exists and is writable, the path is not a folder."""
    p = Path(text)
    d = p.parent
    if p.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a folder, not a file")
    if not d.is_dir():
        raise argparse.ArgumentTypeError(f"folder {d} does not exist" if not d.exists() else f"{d} is not a folder")
    if not os.access(d, os.W_OK):
        raise argparse.ArgumentTypeError(f"folder {d} is not writable")
    return text


def out_dir(text: str) -> str:
    """An output folder (argparse type): a folder, or a path where one can be made (the nearest existing parent
    is a writable folder)."""
    p = Path(text)
    while not p.exists() and p != p.parent:
        p = p.parent
    if not p.is_dir():
        raise argparse.ArgumentTypeError(f"{p} is a file, not a folder")
    if not os.access(p, os.W_OK):
        raise argparse.ArgumentTypeError(f"folder {p} is not writable")
    return text
