"""Mesh comparison measures shared by the comparison scripts, computed with pymeshlab."""

import pymeshlab


def hausdorff_both_ways(a_path, b_path, samples, diagonal_of=0):
    """Hausdorff distance sampled from a to b and from b to a.

    Returns [(mean, max) a->b, (mean, max) b->a] in percent of the bounding-box diagonal of
    mesh `diagonal_of` (0 for a, 1 for b). Every option is passed explicitly because pymeshlab
    keeps options from an earlier call in the same process; `maxdist` is 100% of the diagonal
    so that no distance is clipped (pymeshlab's default stops at 5%).
    """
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
