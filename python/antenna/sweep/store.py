"""A sweep's folder: its manifest and its table, one Parquet file per chunk, written as they come.

- ``sweep.json``: the manifest (the experiment, its options, the design, the base
  configuration's TOML, the chunk size, and a hash of them); a sweep started again on the folder
  must have the same, and then runs only the chunks whose file is missing.
- ``chunk-000000.parquet``, ...: chunk k holds runs ``[k * chunk_size, (k + 1) * chunk_size)``;
  each is written to a temporary name first and renamed (``os.replace``), so a sweep killed at
  any moment leaves whole files only (and temporary ones, removed when it starts again).
- ``.sweep.lock``: held (``flock``) by the sweep writing to the folder; the kernel releases it
  when that process dies, however it dies.

:func:`read` reads the table back, the chunks' columns unified.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import re
import time
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import IO, Any

import antenna
from antenna.extras import require

__all__ = [
    "MANIFEST",
    "DifferentSweep",
    "Folder",
    "chunk_name",
    "design_columns",
    "frame",
    "manifest_hash",
    "read",
    "rows_table",
]

MANIFEST = "sweep.json"
LOCK = ".sweep.lock"
FORMAT = 1
_CHUNK = re.compile(r"chunk-([0-9]{6,})\.parquet")
_TEMP = re.compile(r"\.chunk-[0-9]+\.parquet\.[0-9]+\.tmp")
# The leading and trailing columns of every table; the design's and the experiment's between.
LEADING = ("run", "seed")
TRAILING = ("wall_s", "error")


class DifferentSweep(antenna.InputError):
    """A folder that holds another sweep's table (a different experiment, design or base).

    Parameters
    ----------
    message : str
        What differs, and what to do.
    """

    def __init__(self, message: str) -> None:
        super().__init__(message)


def _arrow() -> Any:
    return require("pyarrow", extra="sweep", feature="a sweep's table")


def _parquet() -> Any:
    return require("pyarrow.parquet", extra="sweep", feature="a sweep's table")


def chunk_name(k: int) -> str:
    """The file name of chunk ``k``.

    Parameters
    ----------
    k : int
        The chunk's index.

    Returns
    -------
    str
        ``chunk-000012.parquet`` for chunk 12.
    """
    return f"chunk-{k:06d}.parquet"


def manifest_hash(fields: Mapping[str, Any]) -> str:
    """The hash of a manifest's fields (its keys in order: a design's order is its runs').

    Parameters
    ----------
    fields : mapping
        The experiment, options, design, base and chunk size.

    Returns
    -------
    str
        A SHA-256, in hex.
    """
    return hashlib.sha256(json.dumps(fields, separators=(",", ":")).encode()).hexdigest()


def rows_table(rows: Sequence[Mapping[str, Any]]) -> Any:
    """A chunk's rows as an Arrow table: the columns in order of first appearance.

    Parameters
    ----------
    rows : sequence of dict
        The rows, in the order of their runs.

    Returns
    -------
    pyarrow.Table
        ``run`` and ``seed`` int64, ``wall_s`` float64, ``error`` string, the others as Arrow
        infers them (a column whose every value is None has the null type).

    Raises
    ------
    TypeError
        When a column's values are of kinds that make no one type (a bool and a string).
    """
    pa = _arrow()
    names: dict[str, None] = {}
    for row in rows:
        names.update(dict.fromkeys(row))
    order = [n for n in LEADING if n in names] + [n for n in names if n not in LEADING + TRAILING]
    order += [n for n in TRAILING if n in names]
    types = {"run": pa.int64(), "seed": pa.int64(), "wall_s": pa.float64(), "error": pa.string()}
    columns = {}
    for name in order:
        values = [row.get(name) for row in rows]
        try:
            columns[name] = pa.array(values, type=types.get(name))
        except (pa.ArrowInvalid, pa.ArrowTypeError) as error:
            raise TypeError(f"column {name!r} holds values of different kinds: {error}") from None
    return pa.table(columns)


def frame(tables: Iterable[Any], design_columns: Sequence[str] = ()) -> Any:
    """The table of a sweep from its chunks' Arrow tables, as a pandas DataFrame.

    Parameters
    ----------
    tables : iterable of pyarrow.Table
        The chunks' tables, in the order of their chunks.
    design_columns : sequence of str, default ()
        The design's columns, placed after ``run`` and ``seed``.

    Returns
    -------
    pandas.DataFrame
        One row per run, sorted by ``run``: ``run``, ``seed``, the design's columns, the
        experiment's (in order of first appearance), ``wall_s``, ``error``.
    """
    pa = _arrow()
    require("pandas", extra="sweep", feature="a sweep's table")
    tables = list(tables)
    if not tables:
        names = [*LEADING, *design_columns, *TRAILING]
        types = {"run": pa.int64(), "seed": pa.int64(), "wall_s": pa.float64(), "error": pa.string()}
        table = pa.table({n: pa.array([], type=types.get(n, pa.null())) for n in names})
    else:
        table = pa.concat_tables(tables, promote_options="permissive").sort_by("run")
    present = table.column_names
    middle = [c for c in design_columns if c in present]
    middle += [c for c in present if c not in LEADING + TRAILING and c not in middle]
    order = [c for c in LEADING if c in present] + middle + [c for c in TRAILING if c in present]
    return table.select(order).to_pandas()


def _fsync_write(path: Path, write: Any) -> None:
    with open(path, "wb") as f:
        write(f)
        f.flush()
        os.fsync(f.fileno())


class Folder:
    """A sweep's folder, locked for the sweep that writes to it (see the module's docs).

    Parameters
    ----------
    path : str or pathlib.Path
        The folder; made when missing.

    Raises
    ------
    antenna.StorageError
        When another sweep holds the folder, or it cannot be made.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            self._lock: IO[str] | None = open(self.path / LOCK, "a")  # held until close()
        except OSError as error:
            raise antenna.StorageError(f"cannot write to {self.path}: {error.strerror or error}") from None
        try:
            fcntl.flock(self._lock.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.close()
            self._lock = None
            raise antenna.StorageError(f"another sweep is writing to {self.path}") from None

    def close(self) -> None:
        """Release the folder's lock."""
        if self._lock is not None:
            self._lock.close()
            self._lock = None

    def __enter__(self) -> Folder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def manifest(self) -> dict[str, Any] | None:
        """The folder's manifest, or None when it has none.

        Returns
        -------
        dict or None
            The contents of ``sweep.json``.

        Raises
        ------
        antenna.StorageError
            When ``sweep.json`` is there but cannot be read as a manifest.
        """
        path = self.path / MANIFEST
        if not path.exists():
            return None
        try:
            manifest = json.loads(path.read_text())
        except (OSError, ValueError) as error:
            raise antenna.StorageError(f"cannot read {path}: {error}") from None
        if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
            raise antenna.StorageError(f"{path} is not a sweep's manifest (format {FORMAT})")
        return manifest

    def chunk_files(self) -> dict[int, Path]:
        """The chunk files in the folder, by chunk index.

        Returns
        -------
        dict of int to pathlib.Path
            Every ``chunk-NNNNNN.parquet``.
        """
        found = {}
        for path in self.path.iterdir():
            match = _CHUNK.fullmatch(path.name)
            if match:
                found[int(match.group(1))] = path
        return found

    def stored_chunk_size(self, fields: Mapping[str, Any]) -> int | None:
        """The chunk size of the sweep already in the folder, when it is this one.

        Parameters
        ----------
        fields : mapping
            The sweep's ``experiment``, ``options``, ``design`` and ``base``.

        Returns
        -------
        int or None
            The manifest's chunk size; None for a folder without a manifest.

        Raises
        ------
        DifferentSweep
            When the folder holds another sweep (its manifest differs), or chunk files
            without a manifest.
        """
        manifest = self.manifest()
        if manifest is None:
            if self.chunk_files():
                raise DifferentSweep(f"{self.path} holds chunk files but no {MANIFEST}: choose another folder")
            return None
        differ = [key for key in fields if manifest.get(key) != fields[key]]
        if differ:
            raise DifferentSweep(
                f"{self.path} holds another sweep (its {', '.join(differ)} differ): choose another folder "
                "or remove it to start again"
            )
        size = manifest.get("chunk_size")
        if isinstance(size, bool) or not isinstance(size, int) or size < 1:
            raise antenna.StorageError(f"{self.path / MANIFEST}: chunk_size {size!r} is not a whole number")
        return size

    def start(self, fields: Mapping[str, Any], chunk_size: int, runs: int) -> None:
        """Write the manifest (or check the one there), and remove stale temporary files.

        Parameters
        ----------
        fields : mapping
            The sweep's ``experiment``, ``options``, ``design`` and ``base``.
        chunk_size : int
            Runs per chunk.
        runs : int
            Runs in the design.

        Raises
        ------
        DifferentSweep
            When the folder holds another sweep, or the same with another chunk size.
        """
        stored = self.stored_chunk_size(fields)
        if stored is not None and stored != chunk_size:
            raise DifferentSweep(
                f"{self.path} holds this sweep in chunks of {stored} runs, not {chunk_size}: "
                "resume it with its own chunk size"
            )
        hashed = {**fields, "chunk_size": chunk_size}
        manifest = {
            "format": FORMAT,
            **hashed,
            "runs": runs,
            "hash": manifest_hash(hashed),
            "antenna_version": antenna.__version__,
        }
        existing = self.manifest()
        if existing is not None and existing.get("hash") != manifest["hash"]:
            raise DifferentSweep(f"{self.path / MANIFEST} has been edited: its hash is not its contents'")
        for path in self.path.iterdir():
            if _TEMP.fullmatch(path.name):
                # A sweep killed while it wrote a chunk: the chunk is run again.
                path.unlink(missing_ok=True)
        if existing is None:
            manifest["created"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
            temp = self.path / f".{MANIFEST}.{os.getpid()}.tmp"
            _fsync_write(temp, lambda f: f.write((json.dumps(manifest, indent=2) + "\n").encode()))
            os.replace(temp, self.path / MANIFEST)

    def done(self, chunks: Mapping[int, Sequence[int]]) -> set[int]:
        """The chunks whose file is there and holds exactly the chunk's runs.

        A file that cannot be read, or holds other runs, is removed: its chunk runs again.

        Parameters
        ----------
        chunks : mapping of int to sequence of int
            Each chunk's run ids.

        Returns
        -------
        set of int
            The chunks already done.
        """
        pq = _parquet()
        done = set()
        for k, path in self.chunk_files().items():
            try:
                runs = pq.read_table(path, columns=["run"]).column("run").to_pylist()
            except Exception:  # a damaged file (written by something else): run the chunk again
                runs = None
            if k in chunks and runs == list(chunks[k]):
                done.add(k)
            else:
                path.unlink(missing_ok=True)
        return done

    def write(self, k: int, table: Any) -> Path:
        """Write chunk ``k``'s table: to a temporary file, synced, then renamed into place.

        Parameters
        ----------
        k : int
            The chunk's index.
        table : pyarrow.Table
            Its rows (:func:`rows_table`).

        Returns
        -------
        pathlib.Path
            The chunk's file.
        """
        pq = _parquet()
        final = self.path / chunk_name(k)
        temp = self.path / f".{chunk_name(k)}.{os.getpid()}.tmp"
        _fsync_write(temp, lambda f: pq.write_table(table, f))
        os.replace(temp, final)
        return final

    def tables(self, chunks: Iterable[int]) -> list[Any]:
        """The tables of the chunks, in the order given.

        Parameters
        ----------
        chunks : iterable of int
            Chunk indices.

        Returns
        -------
        list of pyarrow.Table
            Each chunk's table.
        """
        pq = _parquet()
        return [pq.read_table(self.path / chunk_name(k)) for k in chunks]


def read(path: str | os.PathLike[str]) -> Any:
    """A sweep's table, read back from its folder (complete or not).

    Parameters
    ----------
    path : str or os.PathLike
        The folder a sweep wrote (``out=``).

    Returns
    -------
    pandas.DataFrame
        One row per run done, sorted by ``run`` (see :func:`antenna.sweep.run`).

    Raises
    ------
    antenna.StorageError
        When the folder has no manifest.
    antenna.MissingExtra
        When pandas or pyarrow is not installed (``pip install 'antenna[sweep]'``).
    """
    folder = Path(path)
    manifest_path = folder / MANIFEST
    try:
        manifest = json.loads(manifest_path.read_text())
    except (OSError, ValueError) as error:
        raise antenna.StorageError(f"cannot read {manifest_path}: {error}") from None
    pq = _parquet()
    files = sorted((int(m.group(1)), p) for p in folder.iterdir() if (m := _CHUNK.fullmatch(p.name)))
    return frame([pq.read_table(p) for _, p in files], design_columns(manifest.get("design", {})))


def design_columns(design: Mapping[str, Any]) -> list[str]:
    """The table's columns of a design (as its ``to_dict()`` gives it): each key, then its factor.

    Parameters
    ----------
    design : mapping
        A design's ``to_dict()``.

    Returns
    -------
    list of str
        Each key in order, followed by ``KEY:scale`` for a scaled key.
    """
    from antenna.sweep.design import SCALE_SUFFIX

    columns = []
    for entry in design.get("axes", design.get("distributions", [])):
        columns.append(entry["key"])
        if "scale" in entry:
            columns.append(entry["key"] + SCALE_SUFFIX)
    return columns
