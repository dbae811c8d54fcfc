"""The scene check as plain data: what the export read and what it guessed, per object, material, light.

The exporter (`export.export_scene`) fills `ExportedScene.checks` with `CheckRecord`s; the
``lucerna.check_scene`` operator, the panel, ``batch.py --json`` (``"warnings"``) and the
report (``report.json`` ``"warnings"``, ``scene_check.csv``) only show them. No bpy here, so
tests and reports use it as it is. See docs/scene_check.md for every record the export makes.

Severities:

* ``INFO``: what was read (reflectance from which node, a light's flux source, the unit
  scale applied, zero-area faces left out): nothing was assumed that changes the lux;
* ``WARNING``: a guess or a skip that can change the lux (no material, not a Principled
  BSDF, a linked base colour, a light without photometric data, hidden objects, a grid
  facing away from every luminaire, a buried luminaire reported by the solver);
* ``ERROR``: the scene cannot be calculated (the export's error, as the check shows it).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

SEVERITIES = ("INFO", "WARNING", "ERROR")
#: what a record is about
CATEGORIES = ("scene", "object", "material", "light", "grid", "solver")


@dataclass(frozen=True)
class CheckRecord:
    severity: str
    #: one of CATEGORIES
    category: str
    #: the object, material or light concerned ('' for the scene)
    name: str
    message: str

    def __post_init__(self):
        if self.severity not in SEVERITIES:
            raise ValueError(f"severity {self.severity!r} is not one of {SEVERITIES}")
        if self.category not in CATEGORIES:
            raise ValueError(f"category {self.category!r} is not one of {CATEGORIES}")

    def to_json(self) -> dict:
        return asdict(self)

    def text(self) -> str:
        """The record without its severity: for a report that gives the severity itself."""
        where = f"{self.category} '{self.name}'" if self.name else self.category
        return f"{where}: {self.message}"


def solver_records(stats) -> list[CheckRecord]:
    """Warnings the solver put in its result's ``stats["warnings"]`` (strings or dicts), as records.

    Tolerant: no stats, no list, or entries of another shape give what can be read.
    """
    raw = (stats or {}).get("warnings") if isinstance(stats, dict) else None
    out = []
    for item in raw or ():
        if isinstance(item, dict):
            name = str(item.get("luminaire") or item.get("object") or item.get("name") or "")
            message = str(item.get("message") or item)
        else:
            name, message = "", str(item)
        out.append(CheckRecord("WARNING", "solver", name, message))
    return out


def records_json(records) -> list[dict]:
    return [r.to_json() for r in records]


def counts(records) -> dict[str, int]:
    out = dict.fromkeys(SEVERITIES, 0)
    for r in records:
        out[r.severity] += 1
    return out
