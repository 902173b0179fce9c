"""The output folder of a batch: its lock, its finished markers, and safe, atomic writes.

Layout (``DIR`` is the folder given with ``-o``)::

    DIR/batch-design.toml          the design file's bytes, as run
    DIR/batch-report.json          written at the end of every run
    DIR/<folder>/<id>.mp4 ...      each stimulus's files (its sidecar ``<id>.json`` last)
    DIR/.lipstim-batch/lock        fcntl lock of the run that is writing (holds its pid)
    DIR/.lipstim-batch/done/<id>.json   the finished marker: hash + sha256 of every file
    DIR/.lipstim-batch/staging/    local workers' scratch space, emptied at every start

Only the process holding the lock writes into ``DIR``.  A stimulus's files are written each to
a temporary name and renamed into place, then its finished marker, so a stimulus is finished
exactly when its marker exists, names the current input hash and every file it lists has
that sha256.  A killed run leaves at most hidden ``.NAME.partial-PID`` files, which the next
run (holding the lock, so no writer is alive) removes.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import json
import os
import re
import shutil
from collections.abc import Iterable, Iterator
from pathlib import Path, PurePosixPath

from stimuli.encode.files import sha256, write_atomic
from visemes.errors import LipstimError

META = ".lipstim-batch"
PARTIAL = re.compile(r"^\..+\.partial-\d+(\.[A-Za-z0-9]+)?$")
MARKER_FORMAT = "lipstim-batch-done/1"


class BatchFolder:
    """Paths and operations on one batch output folder."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.meta = self.root / META
        self.done = self.meta / "done"
        self.staging = self.meta / "staging"
        self.lock_path = self.meta / "lock"

    # --- the lock --------------------------------------------------------------------------

    @contextlib.contextmanager
    def lock(self) -> Iterator[None]:
        """Hold an exclusive fcntl lock on ``DIR/.lipstim-batch/lock`` (with our pid in it).

        Raises :class:`LipstimError` naming the holder's pid if another run holds it.  The
        kernel releases the lock when the holder exits, however it exits.
        """
        self.meta.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.lock_path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                    raise
                holder = os.pread(fd, 64, 0).decode("ascii", "replace").strip() or "unknown"
                raise LipstimError(
                    f"{self.root} is being written by another lipstim batch (pid {holder}, "
                    f"lock {self.lock_path}); wait for it to finish, stop it, or choose "
                    "another -o folder"
                ) from None
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            try:
                yield
            finally:
                os.ftruncate(fd, 0)  # no pid left behind: a finished folder is reproducible
        finally:
            os.close(fd)  # closing the descriptor releases the lock

    # --- paths -----------------------------------------------------------------------------

    def target(self, relpath: str) -> Path:
        """``DIR/relpath``, refusing absolute paths, ``..``, hidden names and symlinks that
        lead out of ``DIR``.  Creates the parent folders."""
        pure = PurePosixPath(relpath)
        if (
            pure.is_absolute()
            or not pure.parts
            or any(p in ("", ".", "..") or p.startswith(".") for p in pure.parts)
        ):
            raise LipstimError(
                f"refusing to write {relpath!r}: not a plain path inside {self.root}"
            )
        path = self.root.joinpath(*pure.parts)
        root = self.root.resolve()
        # Resolved and checked before anything is created: the deepest part that exists (a
        # dangling symlink counts) must lie inside the output folder.
        probe = path.parent
        while not probe.exists() and not probe.is_symlink() and probe != self.root:
            probe = probe.parent
        if not probe.resolve().is_relative_to(root):
            raise LipstimError(
                f"refusing to write {path}: a symlink leads out of the output folder {self.root}"
            )
        path.parent.mkdir(parents=True, exist_ok=True)
        if not path.parent.resolve().is_relative_to(root):
            raise LipstimError(
                f"refusing to write {path}: a symlink leads out of the output folder {self.root}"
            )
        if path.is_symlink():
            raise LipstimError(f"refusing to write {path}: it is a symlink; remove it")
        return path

    def marker_path(self, stimulus_id: str) -> Path:
        return self.done / f"{stimulus_id}.json"

    # --- finished markers ------------------------------------------------------------------

    def read_marker(self, stimulus_id: str) -> dict | None:
        """The finished marker of a stimulus, or None if it is missing or unreadable."""
        try:
            marker = json.loads(self.marker_path(stimulus_id).read_text("utf-8"))
        except (OSError, ValueError):
            return None
        if not isinstance(marker, dict) or marker.get("format") != MARKER_FORMAT:
            return None
        return marker

    def finished(self, stimulus_id: str, input_hash: str) -> bool:
        """True if the stimulus's marker names ``input_hash`` and all its files are intact."""
        marker = self.read_marker(stimulus_id)
        if marker is None or marker.get("hash") != input_hash:
            return False
        files = marker.get("files")
        if not isinstance(files, dict) or not files:
            return False
        for rel, digest in files.items():
            try:
                path = self.target(rel)
            except LipstimError:
                return False
            if not path.is_file() or sha256(path) != digest:
                return False
        return True

    def write_stimulus(
        self, stimulus_id: str, stem: str, input_hash: str, files: dict[str, bytes], info: dict
    ) -> dict[str, str]:
        """Write one stimulus's files atomically, its sidecar last of them, then its marker;
        all of them or none (a failure removes those already written).

        ``files`` maps paths relative to the stimulus's folder (``aba.mp4``,
        ``aba_frames/aba_00000.png``) to bytes; ``stem`` is ``folder/id``.  Files listed by an
        older marker of this id and not written now are removed.  Returns the relative paths
        written (below ``DIR``) with their sha256.
        """
        folder = str(PurePosixPath(stem).parent)
        prefix = "" if folder == "." else folder + "/"
        sidecar = f"{stimulus_id}.json"
        old = self.read_marker(stimulus_id)
        self.marker_path(stimulus_id).unlink(missing_ok=True)  # unfinished from here on
        order = sorted(files, key=lambda r: (r == sidecar, r))
        targets = {rel: self.target(prefix + rel) for rel in order}  # all checked first
        for path in targets.values():
            if path.is_dir():
                raise LipstimError(f"cannot write {path}: a folder is in the way; remove it")
        written: dict[str, str] = {}
        try:
            for rel in order:
                data = files[rel]
                write_atomic(targets[rel], data)
                written[prefix + rel] = hashlib.sha256(data).hexdigest()
        except BaseException:
            # all or nothing: none of this stimulus's files may stay looking finished
            for rel in order:
                if prefix + rel in written:
                    targets[rel].unlink(missing_ok=True)
            raise
        if old and isinstance(old.get("files"), dict):
            for rel in old["files"]:
                if rel not in written:
                    with contextlib.suppress(LipstimError, OSError):
                        self.target(rel).unlink(missing_ok=True)
        marker = {
            "format": MARKER_FORMAT,
            "id": stimulus_id,
            "stem": stem,
            "hash": input_hash,
            "files": written,
            **info,
        }
        self.done.mkdir(parents=True, exist_ok=True)
        write_atomic(self.marker_path(stimulus_id), json.dumps(marker, indent=1, sort_keys=True))
        return written

    def annotate(self, stimulus_id: str, stem: str, annotation: dict) -> bool:
        """Set ``annotation``'s records in a finished stimulus's sidecar, and its sha256 in
        the marker, if the sidecar holds other ones; True if it was rewritten."""
        path = self.target(f"{stem}.json")
        sidecar = json.loads(path.read_text(encoding="utf-8"))
        if all(sidecar.get(k) == v for k, v in annotation.items()):
            return False
        from stimuli.designs.pipeline.sidecar import sidecar_text

        data = sidecar_text(sidecar | annotation).encode()
        marker = self.read_marker(stimulus_id)
        self.marker_path(stimulus_id).unlink(missing_ok=True)  # unfinished until rewritten
        write_atomic(path, data)
        marker["files"][f"{stem}.json"] = hashlib.sha256(data).hexdigest()
        write_atomic(self.marker_path(stimulus_id), json.dumps(marker, indent=1, sort_keys=True))
        return True

    def adopt(self, stimulus_id: str, stem: str, key: str, info: dict) -> None:
        """Write the finished marker of a stimulus whose files are already in place (as its
        sidecar lists them), with the sha256 they have now."""
        sidecar = self.target(f"{stem}.json")
        folder = str(PurePosixPath(stem).parent)
        prefix = "" if folder == "." else folder + "/"
        names = [*json.loads(sidecar.read_text(encoding="utf-8"))["sha256"], sidecar.name]
        files = {prefix + n: sha256(self.target(prefix + n)) for n in names}
        marker = {"format": MARKER_FORMAT, "id": stimulus_id, "stem": stem, "hash": key,
                  "files": files, **info}  # fmt: skip
        self.done.mkdir(parents=True, exist_ok=True)
        write_atomic(self.marker_path(stimulus_id), json.dumps(marker, indent=1, sort_keys=True))

    # --- cleaning up after a killed run ----------------------------------------------------

    def clean(self, folders: Iterable[str]) -> list[Path]:
        """Remove what a killed run can leave: the staging folder and hidden partial files in
        ``DIR``, the given stimulus folders and their ``*_frames`` folders.  Call it only
        while holding the lock.  Returns the partial files removed."""
        shutil.rmtree(self.staging, ignore_errors=True)
        removed = []
        dirs = {self.root, self.done}
        for folder in folders:
            if folder:
                dirs.add(self.root / folder)
        for d in list(dirs):
            if d.is_dir() and not d.is_symlink():
                dirs.update(p for p in d.glob("*_frames") if p.is_dir() and not p.is_symlink())
        root = self.root.resolve()
        for d in sorted(dirs):
            # never into a symlinked folder, nor one that resolves out of the output folder
            if not d.is_dir() or (d != self.root and d.is_symlink()):
                continue
            if not d.resolve().is_relative_to(root):
                continue
            for p in d.iterdir():
                if PARTIAL.match(p.name) and p.is_file() and not p.is_symlink():
                    p.unlink()
                    removed.append(p)
        return removed
