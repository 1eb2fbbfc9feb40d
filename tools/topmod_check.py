"""Rule files in the paper's and TopMod's terms, run by the `facelsys` command to PLY, STL and
3MF, read back and compared with geometric facts rather than with facelsys's own formulas:
regular solids where TopMod's defaults make them, TopMod's angle as the dihedral on the base
less 90 degrees, its lengths, scale and segments, the star double stellation's points, the
pentagonalization offset's corners, the terrain's reproducibility, the paper's names.

Run: python tools/topmod_check.py  (prints PASS/FAIL per fact; exit 1 on any FAIL). The unit
tests against TopMod's construction are tests/test_topmod_ops.py; this checks the whole path
a user takes, file to printed mesh.
"""

import math
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import trimesh

from facelsys.core.seeds import make_seed
from facelsys.io import load_mesh

OUT = Path(tempfile.mkdtemp(prefix="topmod-check-"))
results = []


def run(name, text, n=1, extra=()):
    f = OUT / f"{name}.flsys"
    f.write_text(text)
    o = OUT / f"{name}.ply"
    p = subprocess.run(
        ["facelsys", "run", str(f), "-n", str(n), "-o", str(o), "-q", *extra],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 0, (name, p.returncode, p.stderr)
    return load_mesh(o), p


def faces(m, label):
    k = m.labels.names.index(label)
    out = []
    for f in np.flatnonzero(m.face_label == k):
        a, b = m.face_offsets[f], m.face_offsets[f + 1]
        out.append(m.vertices[m.corner_vertex[a:b]])
    return out


def normal(P):
    n = np.zeros(3)
    for i in range(len(P)):
        n += np.cross(P[i], P[(i + 1) % len(P)])
    return n / np.linalg.norm(n)


def planar(P):
    c = P.mean(0)
    n = normal(P)
    return float(np.max(np.abs((P - c) @ n)))


def edges(P):
    return np.linalg.norm(P - np.roll(P, -1, axis=0), axis=1)


def dihedral_on_base(base_n, P):
    # interior dihedral of the new solid between its base (outward normal -base_n: the new
    # solid stands on the parent face's outside) and face P sharing an edge with it
    return 180 - math.degrees(math.acos(np.clip(-base_n @ normal(P), -1, 1)))


def check(name, ok, detail):
    results.append((name, bool(ok), detail))
    print(("PASS" if ok else "FAIL"), name, detail)


ONE = "paint B\npaint A where face == 0\n"  # the rule rewrites seed face 0 only
HEAD = "label A #c8c8c8\nlabel T #2864ff\nlabel S #28c864\nlabel C #e03c28\nlabel B #c8c8c8\n"

# 1. cubical extrusion, TopMod's Segments: repeat 3, height 0.2, scale 0.8, twist 10
m, _ = run(
    "extrude_repeat",
    "seed cube\n"
    + HEAD
    + ONE
    + "rule A -> extrude(height: 0.2, scale: 0.8, twist: 10, repeat: 3) { top: T, sides: S }\n",
)
cap = faces(m, "T")[0]
base_n = normal(cap)
c = cap.mean(0)
lift = abs(c @ base_n) - 0.5
size = edges(cap).mean()
check("extrude repeat: heights add", abs(lift - 0.6) < 1e-6, f"lift {lift:.6f} (0.6)")
check(
    "extrude repeat: scale compounds", abs(size - 0.8**3) < 1e-6, f"edge {size:.6f} ({0.8**3:.6f})"
)
check(
    "extrude repeat: 3 rings of sides",
    len(faces(m, "S")) == 12,
    f"{len(faces(m, 'S'))} side quads (12)",
)
# twist compounds: angle between cap edge 0 and the nearest parent edge direction (mod 90)
e = cap[1] - cap[0]
e -= (e @ base_n) * base_n
ang = [math.degrees(math.acos(abs(np.clip(e @ d / np.linalg.norm(e), -1, 1)))) for d in np.eye(3)]
check(
    "extrude repeat: twist compounds to 30 deg",
    abs(min(ang) - 30) < 1e-5 or abs(min(ang) - 60) < 1e-5,
    f"angles to axes {sorted(ang)[:2]}",
)

# 2. icosahedral on an icosahedron's face: the default tilt 48.19 makes a regular icosahedron;
# angle 30 -> dihedral 120
for angle, want in ((None, 138.1897), (30.0, 120.0), (60.0, 150.0)):
    arg = "" if angle is None else f"(angle: {angle})"
    m, _ = run(
        f"ico_{angle}",
        "seed icosahedron\n"
        + HEAD
        + ONE
        + f"rule A -> icosahedral{arg} {{ top: T, sides: S, corners: C }}\n",
    )
    # the base face is gone; its plane: the parent face of the seed icosahedron #0
    s0 = make_seed("icosahedron")
    P0 = s0.vertices[s0.corner_vertex[s0.face_offsets[0] : s0.face_offsets[1]]]
    bn = normal(P0)
    # side triangles: those sharing an edge with the base triangle
    base_edges = {
        tuple(sorted((tuple(np.round(P0[i], 9)), tuple(np.round(P0[(i + 1) % 3], 9)))))
        for i in range(3)
    }
    dihs = []
    for lab in ("S", "C"):
        for P in faces(m, lab):
            es = {
                tuple(sorted((tuple(np.round(P[i], 9)), tuple(np.round(P[(i + 1) % len(P)], 9)))))
                for i in range(len(P))
            }
            if es & base_edges:
                dihs.append(dihedral_on_base(bn, P))
    check(
        f"icosahedral angle {angle}: dihedral on the base",
        len(dihs) == 3 and max(abs(d - want) for d in dihs) < 1e-3,
        f"{[round(d, 4) for d in dihs]} ({want})",
    )
    if angle is None:
        allP = faces(m, "S") + faces(m, "C") + faces(m, "T")
        L = np.concatenate([edges(P) for P in allP])
        check(
            "icosahedral default: a regular icosahedron (all new edges = parent edge)",
            np.ptp(L) < 1e-9 * 10 and abs(L.mean() - edges(P0).mean()) < 1e-6,
            f"edges {L.min():.6f}..{L.max():.6f} parent {edges(P0).mean():.6f}",
        )

# 3. dodecahedral on a pentagon of the dodecahedron: regular; angle -> dihedral 90 + angle; length1
sd = make_seed("dodecahedron")
D0 = sd.vertices[sd.corner_vertex[sd.face_offsets[0] : sd.face_offsets[1]]]
dn = normal(D0)
de = edges(D0).mean()
dedges = {
    tuple(sorted((tuple(np.round(D0[i], 9)), tuple(np.round(D0[(i + 1) % 5], 9)))))
    for i in range(5)
}


def touching(P):
    es = {
        tuple(sorted((tuple(np.round(P[i], 9)), tuple(np.round(P[(i + 1) % len(P)], 9)))))
        for i in range(len(P))
    }
    return bool(es & dedges)


for angle, want in ((None, 116.5651), (40.0, 130.0)):
    arg = "" if angle is None else f"(angle: {angle})"
    m, _ = run(
        f"dodeca_{angle}",
        "seed dodecahedron\n"
        + HEAD
        + ONE
        + f"rule A -> dodecahedral{arg} {{ top: T, sides: S, corners: C }}\n",
    )
    sides = faces(m, "S")
    d = [dihedral_on_base(dn, P) for P in sides if touching(P)]
    check(
        f"dodecahedral angle {angle}: edge pentagons' dihedral on the base",
        len(d) == 5 and max(abs(x - want) for x in d) < 1e-3,
        f"{[round(x, 4) for x in d]} ({want})",
    )
    if angle is None:
        allP = sides + faces(m, "C") + faces(m, "T")
        L = np.concatenate([edges(P) for P in allP])
        pl = max(planar(P) for P in allP)
        check(
            "dodecahedral default: a regular dodecahedron",
            np.ptp(L) < 1e-8 and abs(L.mean() - de) < 1e-8 and pl < 1e-9,
            f"edges {L.min():.9f}..{L.max():.9f} (parent {de:.9f}), planarity {pl:.1e}",
        )
m, _ = run(
    "dodeca_l1",
    "seed dodecahedron\n"
    + HEAD
    + ONE
    + "rule A -> dodecahedral(length1: 2) { top: T, sides: S, corners: C }\n",
)
# the edge rising from each parent corner: from a parent corner to a new vertex
V = m.vertices
Pc = [tuple(np.round(p, 9)) for p in D0]
rise = []
for P in faces(m, "S") + faces(m, "C"):
    for i in range(len(P)):
        a, b = P[i], P[(i + 1) % len(P)]
        if tuple(np.round(a, 9)) in Pc and tuple(np.round(b, 9)) not in Pc:
            rise.append(np.linalg.norm(b - a))
rise = np.array(rise)
check(
    "dodecahedral length1 2: rising edges = 2 parent edges",
    len(rise) and np.ptp(rise) < 1e-9 and abs(rise.mean() - 2 * de) < 1e-9,
    f"{len(rise)} rising edges {rise.min():.6f}..{rise.max():.6f} (want {2 * de:.6f})",
)

# 4. double stellation, TopMod's star: secondary points in the base plane at centroid(p_i, p_i+1, c)
m, _ = run(
    "star",
    "seed cube\n"
    + HEAD
    + "paint B\npaint A where face == 0\nrule A -> double_stellate(star: true) { sides: S }\n",
)
sc = make_seed("cube")
Q = sc.vertices[sc.corner_vertex[sc.face_offsets[0] : sc.face_offsets[1]]]
qn = normal(Q)
qc = Q.mean(0)
want = {tuple(np.round((Q[i] + Q[(i + 1) % 4] + qc) / 3, 9)) for i in range(4)}
new = {tuple(np.round(v, 9)) for P in faces(m, "S") for v in P} - {tuple(np.round(q, 9)) for q in Q}
inplane = [v for v in new if abs((np.array(v) - qc) @ qn) < 1e-9]
check(
    "double_stellate star: secondary points at centroid(p_i, p_i+1, c) in the base plane",
    want <= new and len(inplane) == 4,
    f"{len(new)} new points, {len(inplane)} in the base plane",
)

# 5. small rhombicuboctahedral on a cube face: all edges 1, planar, square-square dihedral 135
m, _ = run(
    "rhombi",
    "seed cube\n"
    + HEAD
    + ONE
    + "rule A -> rhombicuboctahedral "
    + "{ top: T, sides: S, corners: C, band: S, upper_corners: C, upper: S }\n",
)
names = [n for n in m.labels.names]
newP = [P for lab in ("T", "S", "C") for P in faces(m, lab)]
L = np.concatenate([edges(P) for P in newP])
check(
    "rhombicuboctahedral default: unit edges, planar",
    np.ptp(L) < 1e-9 and abs(L.mean() - 1) < 1e-9 and max(planar(P) for P in newP) < 1e-9,
    f"{len(newP)} new faces, edges {L.min():.9f}..{L.max():.9f}",
)
base_sq = {
    tuple(sorted((tuple(np.round(Q[i], 9)), tuple(np.round(Q[(i + 1) % 4], 9))))) for i in range(4)
}
d = []
for P in newP:
    es = {
        tuple(sorted((tuple(np.round(P[i], 9)), tuple(np.round(P[(i + 1) % len(P)], 9)))))
        for i in range(len(P))
    }
    if es & base_sq:
        d.append(dihedral_on_base(qn, P))
check(
    "rhombicuboctahedral: first band on the base at 135 deg",
    len(d) == 4 and max(abs(x - 135) for x in d) < 1e-6,
    f"{[round(x, 4) for x in d]}",
)

# 6. pentagonalization with offset: no straight corners, no zero-area STL triangles, prints
for off in (0.0, 0.1):
    m, p = run(
        f"pent_{off}",
        "seed cube\n" + HEAD + f"paint A\neach {{ pentagonal(offset: {off}) }}\n",
        n=2,
    )
    ang = []
    for P in [
        m.vertices[m.corner_vertex[m.face_offsets[f] : m.face_offsets[f + 1]]]
        for f in range(m.n_faces)
    ]:
        for i in range(len(P)):
            a = P[i - 1] - P[i]
            b = P[(i + 1) % len(P)] - P[i]
            ang.append(
                math.degrees(
                    math.acos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1, 1))
                )
            )
    stl = OUT / f"pent_{off}.stl"
    subprocess.run(
        ["facelsys", "run", str(OUT / f"pent_{off}.flsys"), "-n", "2", "-o", str(stl), "-q"],
        check=False,
    )
    t = trimesh.load(stl)
    zero = int((t.area_faces < 1e-12).sum())
    ck = subprocess.run(
        [
            "facelsys",
            "run",
            str(OUT / f"pent_{off}.flsys"),
            "-n",
            "2",
            "-o",
            str(OUT / "report.ply"),
        ],
        capture_output=True,
        text=True,
    )
    flaws = [line for line in ck.stderr.splitlines() if "not printable" in line]
    if off == 0.0:
        check(
            "pentagonal offset 0 (the paper's): 180-degree corners exist (the reported flaw)",
            max(ang) > 179.9,
            f"max corner {max(ang):.3f}, zero-area STL triangles {zero}",
        )
    else:
        check(
            "pentagonal offset 0.1: no straight corner or zero-area triangle, no contact reported",
            max(ang) < 179 and zero == 0 and not flaws,
            f"max corner {max(ang):.3f}, zero-area {zero}, "
            f"report: {flaws or 'no finding but bent faces (advisory)'}",
        )

# 7. Doo-Sabin extrusion scale: cap(s) about its centroid = s * cap(1)
caps = {}
for s in (1.0, 0.5):
    m, _ = run(
        f"ds_{s}",
        "seed cube\n"
        + HEAD
        + ONE
        + f"rule A -> doo_sabin(tau: 0.25, scale: {s}) {{ top: T, sides: S }}\n",
    )
    caps[s] = faces(m, "T")[0]
c1 = caps[1.0].mean(0)
c2 = caps[0.5].mean(0)
check(
    "doo_sabin scale 0.5: cap = half the scale-1 cap about its centroid",
    np.allclose(c1, c2, atol=1e-9)
    and np.allclose(caps[0.5] - c2, 0.5 * (caps[1.0] - c1), atol=1e-9),
    f"centroids {c1.round(6)} {c2.round(6)}",
)

# 8. the paper's terrain: Loop + random vertex displacement, reproducible
a, _ = run(
    "terrain",
    "seed cube\n" + HEAD + "paint A\neach { loop_style displace(amount: 0.02) }\n",
    n=3,
    extra=("--seed", "7"),
)
b, _ = run(
    "terrain",
    "seed cube\n" + HEAD + "paint A\neach { loop_style displace(amount: 0.02) }\n",
    n=3,
    extra=("--seed", "7"),
)
c, _ = run(
    "terrain8",
    "seed cube\n" + HEAD + "paint A\neach { loop_style displace(amount: 0.02) }\n",
    n=3,
    extra=("--seed", "8"),
)
check(
    "terrain: same seed bit-identical, other seed differs",
    np.array_equal(a.vertices, b.vertices) and not np.array_equal(a.vertices, c.vertices),
    f"{a.n_faces} faces",
)

# 9. aliases
m, _ = run(
    "aliases",
    "seed cube\n"
    + HEAD
    + "paint A\nrule A -> cubical { top: T, sides: S }\nrule T -> tetrahedral { sides: C }\n",
    n=2,
)
# 6 quads -> 6 caps + 24 sides; then each cap -> 4 triangles, no cap: 24 + 24
check(
    "aliases cubical/tetrahedral run as extrude/stellate",
    m.n_faces == 48,
    f"{m.n_faces} faces (48)",
)

bad = sum(not ok for _, ok, _ in results)
print(f"{len(results) - bad} of {len(results)} held-back checks pass")
sys.exit(1 if bad else 0)
