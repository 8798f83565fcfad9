"""A sweep's folder: ``results.parquet`` (one row per sample and run), ``sweep.toml`` (the
sweep as run, the package version and the base scenario as resolved) and, while it runs,
``parts/``.

A finished sample's rows are written at once as a small file of their own in ``parts/``
(written beside and renamed: whole or absent), so a killed sweep loses no finished sample.
``results.parquet`` -- one table, typed by the sweep (results.schema) -- is rewritten from
them every few seconds and when the sweep ends (atomically, then the parts it holds are
removed): a whole table at every instant, at most ``CONSOLIDATE_S`` behind while a sweep
runs. A folder holds one sweep: another one is refused, and the same one again only with
``resume`` (its finished samples are then kept and not run again).
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from .. import __version__, toml
from ..errors import ConfigError
from .run import METRICS
from .spec import SweepSpec

RESULTS, SWEEP, PARTS = "results.parquet", "sweep.toml", "parts"
CONSOLIDATE_S = 5.0


def schema(spec: SweepSpec) -> pa.Schema:
    """The table's columns: sample, seed, one per axis (typed by its values), run, status,
    error, the metrics, wall_s."""
    return pa.schema([("sample", pa.int64()), ("seed", pa.int64()),
                      *[(a.key, _axis_type(a)) for a in spec.axes],
                      ("run", pa.string()), ("status", pa.string()), ("error", pa.string()),
                      *[(m, pa.float64()) for m in METRICS], ("wall_s", pa.float64())])


def _axis_type(axis) -> pa.DataType:
    if axis.random:
        return pa.float64()
    values = axis.values
    if all(isinstance(v, bool) for v in values):
        return pa.bool_()
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return pa.int64()
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return pa.float64()
    return pa.string()                     # strings, and tables or lists as their JSON text (run.cell)


class Results:
    def __init__(self, folder, spec: SweepSpec, resume: bool = False):
        self.folder = Path(folder)
        self.spec = spec
        self.schema = schema(spec)
        self.path = self.folder / RESULTS
        self.parts = self.folder / PARTS
        self._tables: dict[int, pa.Table] = {}        # sample -> its rows
        self._held: set[int] = set()                   # the samples results.parquet holds
        self._since = time.monotonic()
        kept = self.folder / SWEEP
        if kept.is_file():
            if _digest_of(kept) != spec.digest:
                raise ConfigError(f"holds another sweep (its {SWEEP} differs from {spec.source}); give another --out",
                                  str(self.folder))
            if not resume:
                raise ConfigError("holds this sweep already; --resume continues it, or give another --out",
                                  str(self.folder))
            self._load()
        elif self.path.exists() or self.parts.exists():
            raise ConfigError(f"has a {RESULTS} but no {SWEEP}: not a sweep's folder; give another --out",
                              str(self.folder))

    def _load(self) -> None:
        if self.path.is_file():
            table = pq.read_table(self.path, schema=self.schema)
            for sample in set(table.column("sample").to_pylist()):
                self._tables[sample] = table.filter(pa.compute.equal(table.column("sample"), sample))
            self._held = set(self._tables)
        for part in sorted(self.parts.glob("*.parquet")) if self.parts.is_dir() else ():
            table = pq.read_table(part, schema=self.schema)
            self._tables.setdefault(int(table.column("sample")[0].as_py()), table)

    @property
    def done(self) -> set[int]:
        """The samples whose rows are all in (one per run)."""
        return {s for s, t in self._tables.items() if t.num_rows == len(self.spec.runs)}

    @property
    def rows(self) -> list[dict]:
        return self.table().to_pylist()

    def table(self) -> pa.Table:
        tables = [self._tables[s] for s in sorted(self._tables)]
        return pa.concat_tables(tables) if tables else self.schema.empty_table()

    def start(self, resolved_scenario: dict) -> None:
        """Make the folder and write ``sweep.toml`` (the first time)."""
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"cannot be made ({exc.strerror})", str(self.folder)) from None
        kept = self.folder / SWEEP
        if not kept.is_file():
            _write_atomic(kept, sweep_toml(self.spec, resolved_scenario).encode())

    def add(self, rows: list[dict]) -> None:
        """A finished sample's rows: on disk at once (parts/), in results.parquet soon."""
        sample = rows[0]["sample"]
        if sample in self._tables:
            return
        table = pa.Table.from_pylist(rows, schema=self.schema)
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink)
        self.parts.mkdir(exist_ok=True)
        _write_atomic(self.parts / f"{sample:09d}.parquet", sink.getvalue().to_pybytes())
        self._tables[sample] = table
        if time.monotonic() - self._since >= CONSOLIDATE_S:
            self.consolidate()

    def consolidate(self) -> None:
        """Rewrite results.parquet with every row, then drop the parts it now holds."""
        sink = pa.BufferOutputStream()
        pq.write_table(self.table(), sink)
        _write_atomic(self.path, sink.getvalue().to_pybytes())
        for sample in set(self._tables) - self._held:
            (self.parts / f"{sample:09d}.parquet").unlink(missing_ok=True)
        self._held = set(self._tables)
        self._since = time.monotonic()
        if self.parts.is_dir() and not any(self.parts.iterdir()):
            self.parts.rmdir()


def sweep_toml(spec: SweepSpec, resolved_scenario: dict) -> str:
    """sweep.toml: the sweep as written (normalised), its digest, the version, the base
    scenario as resolved -- TOML written by hand (JSON values are valid TOML values here)."""
    lines = [f"# the sweep as run by biped-adrc {__version__}; results in {RESULTS}",
             f"digest = {json.dumps(spec.digest)}", f"version = {json.dumps(__version__)}",
             f"base = {json.dumps(spec.base)}",
             f"runs = {json.dumps([f'{o}+{c}' for o, c in spec.runs])}",
             f"samples = {spec.samples}", f"seed = {spec.seed}", "", "[scenario]"]
    lines += [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in spec.scenario.items()]
    lines += ["", "[axes]"]
    lines += [f"{json.dumps(a.key)} = {{{a.kind} = {_toml_value(list(a.values))}}}" for a in spec.axes]
    lines += ["", "# the base scenario, resolved (what every sample starts from)", "[resolved]"]
    lines += [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in _flat(resolved_scenario).items()]
    return "\n".join(lines) + "\n"


def _flat(table: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in table.items():
        if isinstance(v, dict) and v:
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, float) and v != v:
        return "nan"
    if isinstance(v, float) and v in (float("inf"), float("-inf")):
        return "inf" if v > 0 else "-inf"
    return json.dumps(v)


def _digest_of(path: Path) -> str | None:
    return toml.read(path, "sweep record").get("digest")


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def read(folder) -> tuple[list[dict], dict]:
    """(rows, sweep record) of a sweep's folder (``biped-adrc report DIR``): results.parquet
    and the parts not yet in it (a sweep still running, or killed)."""
    folder = Path(folder)
    if not (folder / SWEEP).is_file():
        raise ConfigError(f"is not a sweep's folder (no {SWEEP})", str(folder))
    record = toml.read(folder / SWEEP, "sweep record")
    rows = pq.read_table(folder / RESULTS).to_pylist() if (folder / RESULTS).is_file() else []
    held = {r["sample"] for r in rows}
    for part in sorted((folder / PARTS).glob("*.parquet")) if (folder / PARTS).is_dir() else ():
        more = pq.read_table(part).to_pylist()
        if more and more[0]["sample"] not in held:
            rows += more
    return sorted(rows, key=lambda r: r["sample"]), record
