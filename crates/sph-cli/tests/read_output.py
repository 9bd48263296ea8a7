"""Reads sph output with real readers and prints what it found as JSON.

usage: read_output.py vtu FILE | ply FILE | pvd FILE

meshio (https://github.com/nschloe/meshio) reads the VTU and PLY files; the PVD index is
plain XML, read with the standard library, and every file it lists is opened with meshio.
Floats are printed with repr(), so the Rust side can compare them exactly.
"""

import json
import os
import sys
import xml.etree.ElementTree as ET

import meshio
import numpy


def column(values):
    """A field as (n,) for scalars, (n, k) for vectors (VTU scalars read as (n, 1))."""
    a = numpy.asarray(values)
    if a.ndim == 2 and a.shape[1] == 1:
        a = a[:, 0]
    return a


def describe(mesh):
    return {
        "points": [[repr(float(c)) for c in p] for p in mesh.points],
        "point_data": {
            name: [
                [repr(float(c)) for c in v] if numpy.ndim(v) else repr(float(v))
                for v in column(values)
            ]
            for name, values in mesh.point_data.items()
        },
        "cells": {block.type: len(block.data) for block in mesh.cells},
    }


def main():
    kind, path = sys.argv[1], sys.argv[2]
    if kind in ("vtu", "ply"):
        print(json.dumps(describe(meshio.read(path))))
    elif kind == "pvd":
        root = ET.parse(path).getroot()
        assert root.get("type") == "Collection", root.get("type")
        datasets = []
        for ds in root.iter("DataSet"):
            mesh = meshio.read(os.path.join(os.path.dirname(path), ds.get("file")))
            datasets.append(
                {
                    "timestep": float(ds.get("timestep")),
                    "part": int(ds.get("part")),
                    "points": len(mesh.points),
                    "fields": sorted(mesh.point_data.keys()),
                    "min_density": float(column(mesh.point_data["density"]).min()),
                    "ids": sorted(int(i) for i in column(mesh.point_data["id"]))
                    if "id" in mesh.point_data
                    else [],
                }
            )
        print(json.dumps(datasets))
    else:
        raise SystemExit(f"unknown kind {kind}")


if __name__ == "__main__":
    main()
