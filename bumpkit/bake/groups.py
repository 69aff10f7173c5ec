"""Bake groups matched by name: each low-poly part bakes only from its own high-poly part.

Artists keep a scene's parts in place, touching, and name them in pairs: ``Bolt_low``
and ``Bolt_high`` (Substance Painter's "match by mesh name", Marmoset Toolbag's bake
groups; REFERENCE.md 11). A group is every LOW placement and every HIGH placement whose
name has the same *base*: the name with a low or high suffix (``_low``/``_high``,
``_lo``/``_hi``, or the caller's) removed, compared case-insensitively; a name without a
suffix is its own base. Rays of one group are traced against that group's high
placements only, so parts may touch without bleeding into each other's maps.

A placement's name is its glTF node's name, or its primitive's (mesh's) name where the
node has none or the format has no scene graph.

Pure data: names in, groups out (:func:`match_groups`); the bake places each group's
placements itself (:func:`bumpkit.mesh.scene.scene_arrays` with ``instances``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..mesh.model import MeshFile, Primitive

MATCH_MODES = ("auto", "names", "none")
#: suffix pairs recognised by default (case-insensitive), the longer first
LOW_SUFFIXES = ("_low", "_lo")
HIGH_SUFFIXES = ("_high", "_hi")


@dataclass(frozen=True)
class BakeGroup:
    """One bake group: LOW and HIGH placements (indices into each scene's placements) sharing a base name.

    Attributes
    ----------
    name : the base name ("" for the one group of ``--match none``)
    low, high : placement indices
    low_names, high_names : their names, in the same order
    """

    name: str
    low: tuple
    high: tuple
    low_names: tuple = ()
    high_names: tuple = ()


@dataclass
class GroupMatch:
    """The groups found and what could not be matched (one warning each)."""

    groups: list
    warnings: list = field(default_factory=list)
    notes: list = field(default_factory=list)


def placement_names(source) -> list[str]:
    """The name of every placement of a MeshFile's scene, a list of Primitive or one Primitive."""
    if isinstance(source, MeshFile):
        nodes = getattr(source.document, "nodes", None) or []
        names = []
        for inst in source.instances:
            node = nodes[inst.node] if inst.node is not None and 0 <= inst.node < len(nodes) else None
            names.append((getattr(node, "name", None) or "") or source.primitives[inst.primitive].name or "")
        return names
    prims = [source] if isinstance(source, Primitive) else list(source)
    return [p.name or "" for p in prims]


def base_name(name: str, suffixes) -> str:
    """``name`` without the first of ``suffixes`` it ends with (case-insensitive), lower-cased."""
    low = name.lower()
    for s in suffixes:
        if s and low.endswith(s.lower()) and len(low) > len(s):
            return low[: -len(s)]
    return low


def wants_names(low_names: list[str], high_names: list[str]) -> bool:
    """The ``auto`` rule: match by names when both scenes hold more than one named placement."""
    return sum(bool(n) for n in low_names) > 1 and sum(bool(n) for n in high_names) > 1


def match_groups(low_names: list[str], high_names: list[str], mode: str = "auto", *,
                 low_suffix: str | None = None, high_suffix: str | None = None) -> GroupMatch:
    """Bake groups of LOW's and HIGH's placements.

    Parameters
    ----------
    low_names, high_names : each scene's placement names (:func:`placement_names`)
    mode : "names" (groups by base name), "none" (one group: every LOW from every HIGH), or "auto"
        ("names" when both scenes hold more than one named placement, else "none")
    low_suffix, high_suffix : the suffixes to strip instead of LOW_SUFFIXES / HIGH_SUFFIXES

    Returns
    -------
    GroupMatch: groups in LOW's order; a warning per LOW or HIGH placement left without a
    partner (not baked: its texels stay unbaked and are padded), a note per group baked from
    several HIGH placements.
    """
    if mode == "auto":
        mode = "names" if wants_names(low_names, high_names) else "none"
    if mode == "none":
        return GroupMatch([BakeGroup("", tuple(range(len(low_names))), tuple(range(len(high_names))),
                                     tuple(low_names), tuple(high_names))])
    lows = (low_suffix,) if low_suffix else LOW_SUFFIXES
    highs = (high_suffix,) if high_suffix else HIGH_SUFFIXES
    low_base = [base_name(n, lows) for n in low_names]
    high_base = [base_name(n, highs) for n in high_names]
    order = list(dict.fromkeys(low_base))
    found = GroupMatch([])
    for base in order:
        li = tuple(i for i, b in enumerate(low_base) if b == base)
        hi = tuple(i for i, b in enumerate(high_base) if b == base)
        label = ", ".join(repr(low_names[i] or f"#{i}") for i in li)
        if not hi:
            found.warnings.append(f"LOW {label}: no HIGH part matches it by name (base {base!r}); not baked")
            continue
        found.groups.append(BakeGroup(base, li, hi, tuple(low_names[i] for i in li),
                                      tuple(high_names[i] for i in hi)))
        if len(hi) > 1:
            found.notes.append(f"group {base!r}: baked from {len(hi)} HIGH parts "
                               f"({', '.join(repr(high_names[i]) for i in hi)})")
    for i, b in enumerate(high_base):
        if b not in order:
            found.warnings.append(f"HIGH {high_names[i] or f'#{i}'!r}: no LOW part matches it by name "
                                  f"(base {b!r}); nothing bakes from it")
    return found
