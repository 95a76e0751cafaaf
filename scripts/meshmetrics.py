"""Mesh comparison measures shared by the comparison scripts, computed with pymeshlab."""

import json
import subprocess
import sys

import pymeshlab


def hausdorff_both_ways(a_path, b_path, samples, diagonal_of=0):
    """Hausdorff distance sampled from a to b and from b to a.

    Returns [(mean, max) a->b, (mean, max) b->a] in percent of the bounding-box diagonal of
    mesh `diagonal_of` (0 for a, 1 for b).

    Each call measures in a fresh Python process. MeshLab samples the faces from one random
    generator shared by the whole process, so in a shared process a distance depended on the
    calls made before it: the same pair measured twice in one process gave 0.2385 % and then
    0.2402 % (igea-loop-1m against cubist's 5000 faces, coarse to full maximum), and a table's
    numbers moved with the order of its cases. A fresh process starts the generator in the
    same state every time, so a pair always gets the same numbers.
    """
    args = [sys.executable, __file__, str(a_path), str(b_path), str(samples), str(diagonal_of)]
    done = subprocess.run(args, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"Hausdorff measurement of {a_path} and {b_path} failed:\n{done.stderr}")
    return [tuple(pair) for pair in json.loads(done.stdout)]


def _measure(a_path, b_path, samples, diagonal_of):
    """`hausdorff_both_ways` in this process. Every option is passed explicitly because
    pymeshlab keeps options from an earlier call in the same process; `maxdist` is 100% of
    the diagonal so that no distance is clipped (pymeshlab's default stops at 5%)."""
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(a_path))
    ms.load_new_mesh(str(b_path))
    diag = ms.mesh(diagonal_of).bounding_box().diagonal()
    out = []
    for sampled, target in ((0, 1), (1, 0)):
        r = ms.get_hausdorff_distance(
            sampledmesh=sampled,
            targetmesh=target,
            savesample=False,
            samplevert=True,
            sampleedge=False,
            samplefauxedge=False,
            sampleface=True,
            samplenum=samples,
            maxdist=pymeshlab.PercentageValue(100.0),
        )
        out.append((100.0 * r["mean"] / diag, 100.0 * r["max"] / diag))
    return out


if __name__ == "__main__":
    a, b, n, d = sys.argv[1:5]
    print(json.dumps(_measure(a, b, int(n), int(d))))
