"""``seededgrasp objects list``: the objects of a named set or folder."""

from __future__ import annotations

from dataclasses import dataclass

import tyro

from seededgrasp.objects.sets import load_set


@dataclass
class ListArgs:
    """List the objects of a set."""

    set: tyro.conf.Positional[str] = "procedural"
    """A set name (ycb, ycb-train, ycb-eval, procedural) or a folder with catalog.json."""


def list_objects(args: ListArgs) -> None:
    objs = load_set(args.set)
    print(f"{objs.name}: {len(objs)} objects")
    for oid in objs.ids:
        e = objs.entry(oid)
        rgb = ",".join(f"{c:.2f}" for c in e["rgb"])
        print(f"  {oid:<28} {e['name']:<22} rgb={rgb}  {e['description']}")


COMMANDS = {"list": list_objects}
