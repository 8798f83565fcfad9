"""A sweep's folder: ``results.parquet`` (one row per sample and run), ``sweep.toml`` (the
sweep as run, the package version and the base scenario as resolved) and, while it runs,
``journal/``.

A finished sample's rows are appended at once to the run's journal (an Arrow IPC stream,
flushed per sample: a record costs microseconds, and a killed process leaves every finished
sample readable). ``results.parquet`` -- one table, typed by the sweep (results.schema),
sorted by sample -- is rewritten from everything every few seconds and when the sweep ends
(atomically; then the journal goes): a whole table at every instant, at most
``CONSOLIDATE_S`` behind a running sweep. A folder holds one sweep: another one is refused,
and the same one again only with ``resume`` (its finished samples are kept, not run again).
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from .. import __version__
from ..analysis.metrics import METRIC_KEYS
from ..core import toml
from ..core.errors import ConfigError
from .run import certified_column
from .spec import SweepSpec

RESULTS, SWEEP, JOURNAL = "results.parquet", "sweep.toml", "journal"
CONSOLIDATE_S = 5.0


def schema(spec: SweepSpec) -> pa.Schema:
    """The table's columns: sample, seed, one per axis (typed by its values), run, status,
    error, the metrics, wall_s."""
    return pa.schema([("sample", pa.int64()), ("seed", pa.int64()),
                      *[(a.key, _axis_type(a)) for a in spec.axes],
                      ("run", pa.string()), ("status", pa.string()), ("error", pa.string()),
                      *[(m, pa.float64()) for m in METRIC_KEYS], ("wall_s", pa.float64()),
                      *[(certified_column(m), pa.float64()) for m in spec.certify]])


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
        self.journal = self.folder / JOURNAL
        self._held = self.schema.empty_table()        # rows as of the last consolidation
        self._new: list[pa.Table] = []                 # rows since
        self._samples: set[int] = set()
        self._writer = self._sink = None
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
        elif self.path.exists() or self.journal.exists():
            raise ConfigError(f"has a {RESULTS} but no {SWEEP}: not a sweep's folder; give another --out",
                              str(self.folder))

    def _load(self) -> None:
        tables = [pq.read_table(self.path, schema=self.schema)] if self.path.is_file() else []
        tables += [t.cast(self.schema) for t in read_journal(self.journal)]
        for table in tables:
            self._keep(table)

    def _keep(self, table: pa.Table) -> None:
        """Rows of finished samples not held yet (a sample's rows always arrive together)."""
        samples = table.column("sample").to_pylist()
        fresh = [i for i, s in enumerate(samples) if s not in self._samples]
        if fresh:
            self._new.append(table.take(fresh) if len(fresh) < len(samples) else table)
            self._samples.update(samples[i] for i in fresh)

    @property
    def done(self) -> set[int]:
        """The samples whose rows are in."""
        return set(self._samples)

    @property
    def rows(self) -> list[dict]:
        return self.table().to_pylist()

    def table(self) -> pa.Table:
        return pa.concat_tables([self._held, *self._new]).sort_by("sample")

    def start(self, resolved_scenario: dict) -> None:
        """Make the folder, write ``sweep.toml`` (the first time) and open this run's journal."""
        try:
            self.journal.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"cannot be made ({exc.strerror})", str(self.folder)) from None
        kept = self.folder / SWEEP
        if not kept.is_file():
            _write_atomic(kept, sweep_toml(self.spec, resolved_scenario).encode())
        number = len(list(self.journal.glob("*.arrows")))
        self._sink = open(self.journal / f"{number:04d}.arrows", "wb")
        self._writer = pa.ipc.new_stream(self._sink, self.schema)

    def add(self, rows: list[dict]) -> None:
        """A finished sample's rows: in the journal at once, in results.parquet soon."""
        if rows[0]["sample"] in self._samples:
            return
        table = pa.Table.from_pylist(rows, schema=self.schema)
        self._writer.write_table(table)
        self._sink.flush()
        self._keep(table)
        if time.monotonic() - self._since >= CONSOLIDATE_S:
            self.consolidate()

    def consolidate(self, final: bool = False) -> None:
        """Rewrite results.parquet with every row; ``final``: then close and drop the journal."""
        self._held, self._new = self.table().combine_chunks(), []
        sink = pa.BufferOutputStream()
        pq.write_table(self._held, sink)
        _write_atomic(self.path, sink.getvalue().to_pybytes())
        self._since = time.monotonic()
        if final:
            if self._writer is not None:
                self._writer.close()
                self._sink.close()
                self._writer = self._sink = None
            for path in self.journal.glob("*.arrows") if self.journal.is_dir() else ():
                path.unlink()
            if self.journal.is_dir():
                self.journal.rmdir()


def read_journal(folder: Path) -> list[pa.Table]:
    """Every whole record of the journals in ``folder`` (a killed writer may leave a torn last one)."""
    out = []
    for path in sorted(folder.glob("*.arrows")) if folder.is_dir() else ():
        try:
            with pa.ipc.open_stream(pa.memory_map(str(path))) as reader:
                while True:
                    try:
                        batch = reader.read_next_batch()
                    except StopIteration:
                        break
                    out.append(pa.Table.from_batches([batch]))
        except (pa.ArrowInvalid, OSError):
            pass                           # empty, or torn: the records before it are in out already
    return out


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
    and the journal's rows not yet in it (a sweep still running, or killed)."""
    folder = Path(folder)
    if not (folder / SWEEP).is_file():
        raise ConfigError(f"is not a sweep's folder (no {SWEEP})", str(folder))
    record = toml.read(folder / SWEEP, "sweep record")
    rows = pq.read_table(folder / RESULTS).to_pylist() if (folder / RESULTS).is_file() else []
    held = {r["sample"] for r in rows}
    for table in read_journal(folder / JOURNAL):
        more = table.to_pylist()
        rows += [r for r in more if r["sample"] not in held]
        held.update(r["sample"] for r in more)
    return sorted(rows, key=lambda r: r["sample"]), record
