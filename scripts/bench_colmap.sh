#!/usr/bin/env bash
# Benchmark of the triangulation/adjustment backends on one rendered orbit, printed as Markdown:
#   - aerograsp build --backend ceres                       (in-process Ceres, stereo rig)
#   - aerograsp build --backend colmap, four COLMAP routes  (point_triangulator or mapper, with
#     or without rig_bundle_adjuster), on our own features, matches and tracks
#   - COLMAP's own complete CPU pipeline (feature_extractor, sequential_matcher, mapper) on the
#     capture's left images: what a user would otherwise reach for (not metric)
# Time per stage comes from each run's --json summary (or the wall clock for COLMAP's commands);
# accuracy against the renderer's gt.json: camera centres after a rigid fit (RMS), the scale of a
# similarity fit, and the median distance of the model points to the true box surface (points
# mapped with the rigid fit; COLMAP's own model with the similarity fit).
#
# Usage: scripts/bench_colmap.sh [WORKDIR]   (env: AEROGRASP_BIN, COLMAP, FRAMES, SIZE)
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
BIN="${AEROGRASP_BIN:-$ROOT/build/bin/aerograsp}"
COLMAP="${COLMAP:-colmap}"
FRAMES="${FRAMES:-48}"
SIZE="${SIZE:-1280x720}"
WORK="${1:-$(mktemp -d /tmp/aerograsp-bench-colmap-XXXXXX)}"
mkdir -p "$WORK"
CAPTURE="$WORK/orbit"
[[ -x "$BIN" ]] || { echo "error: $BIN not built (set AEROGRASP_BIN)" >&2; exit 1; }
command -v "$COLMAP" >/dev/null || { echo "error: $COLMAP not found (scripts/setup.sh installs it)" >&2; exit 1; }

if [[ ! -f "$CAPTURE/gt.json" ]]; then
  echo "rendering a $FRAMES-frame $SIZE orbit into $CAPTURE" >&2
  "$BIN" --quiet synth --kind model --frames "$FRAMES" --size "$SIZE" --force "$CAPTURE"
fi

now() { date +%s.%N; }

# Our pipeline: NAME then build flags.
run_ours() {
  local name="$1"; shift
  echo "aerograsp build: $name" >&2
  "$BIN" --json build "$CAPTURE" -o "$WORK/$name.agm" "$@" 2>"$WORK/$name.log" >"$WORK/$name.json"
  "$BIN" --quiet export "$WORK/$name.agm" --json "$WORK/$name.model.json"
}
run_ours ceres --backend ceres
run_ours colmap-triangulate-rig --backend colmap --colmap.mode triangulate --colmap.rig true
run_ours colmap-triangulate-ba --backend colmap --colmap.mode triangulate --colmap.rig false
run_ours colmap-mapper-rig --backend colmap --colmap.mode mapper --colmap.rig true
run_ours colmap-mapper-svd --backend colmap --colmap.mode mapper --colmap.rig false

# COLMAP's own pipeline on the left images.
REF="$WORK/colmap-reference"
if [[ ! -f "$REF/times" ]]; then
  echo "COLMAP's own pipeline (feature_extractor, sequential_matcher, mapper)" >&2
  rm -rf "$REF"; mkdir -p "$REF/sparse" "$REF/text"
  t0=$(now)
  "$COLMAP" feature_extractor --database_path "$REF/database.db" --image_path "$CAPTURE/left" \
    --ImageReader.single_camera 1 --SiftExtraction.use_gpu 0 >"$REF/feature_extractor.log" 2>&1
  t1=$(now)
  "$COLMAP" sequential_matcher --database_path "$REF/database.db" --SiftMatching.use_gpu 0 \
    >"$REF/sequential_matcher.log" 2>&1
  t2=$(now)
  "$COLMAP" mapper --database_path "$REF/database.db" --image_path "$CAPTURE/left" \
    --output_path "$REF/sparse" >"$REF/mapper.log" 2>&1
  t3=$(now)
  best=$(for d in "$REF"/sparse/*/; do
    echo "$(stat -c %s "$d/images.bin") $d"; done | sort -n | tail -1 | cut -d' ' -f2)
  "$COLMAP" model_converter --input_path "$best" --output_path "$REF/text" --output_type TXT \
    >"$REF/model_converter.log" 2>&1
  echo "$t0 $t1 $t2 $t3" >"$REF/times"
fi

python3 - "$WORK" "$CAPTURE/gt.json" <<'EOF'
import json, math, os, sys

work, gt_path = sys.argv[1], sys.argv[2]
gt = {f["name"]: f["T_left_from_object"] for f in json.load(open(gt_path))["frames"]}
HALF = (0.08, 0.05, 0.035)  # The rendered box: 0.16 x 0.10 x 0.07 m, base centre at the origin.

def inv_centre(T):  # Camera centre of a cam_from_object (4x4, or 3x4 / 4x4 flattened by rows).
    if not isinstance(T[0], list): T = [T[i:i + 4] for i in range(0, len(T), 4)]
    R = [row[:3] for row in T[:3]]; t = [T[i][3] for i in range(3)]
    return [-sum(R[j][i] * t[j] for j in range(3)) for i in range(3)]

def jacobi_max_eigvec(N):  # Symmetric 4x4: eigenvector of the largest eigenvalue.
    a = [row[:] for row in N]; v = [[float(i == j) for j in range(4)] for i in range(4)]
    for _ in range(100):
        off = sum(a[i][j] ** 2 for i in range(4) for j in range(4) if i != j)
        if off < 1e-30: break
        for p in range(4):
            for q in range(p + 1, 4):
                if abs(a[p][q]) < 1e-300: continue
                th = 0.5 * math.atan2(2 * a[p][q], a[q][q] - a[p][p])
                c, s = math.cos(th), math.sin(th)
                for k in range(4):
                    akp, akq = a[k][p], a[k][q]
                    a[k][p], a[k][q] = c * akp - s * akq, s * akp + c * akq
                for k in range(4):
                    apk, aqk = a[p][k], a[q][k]
                    a[p][k], a[q][k] = c * apk - s * aqk, s * apk + c * aqk
                for k in range(4):
                    vkp, vkq = v[k][p], v[k][q]
                    v[k][p], v[k][q] = c * vkp - s * vkq, s * vkp + c * vkq
    i = max(range(4), key=lambda k: a[k][k])
    return [v[k][i] for k in range(4)]

def fit(src, dst, with_scale):  # dst ~ s R src + t (Horn's quaternion method).
    n = len(src)
    ms = [sum(p[i] for p in src) / n for i in range(3)]; md = [sum(p[i] for p in dst) / n for i in range(3)]
    A = [[p[i] - ms[i] for i in range(3)] for p in src]; B = [[p[i] - md[i] for i in range(3)] for p in dst]
    S = [[sum(a[i] * b[j] for a, b in zip(A, B)) for j in range(3)] for i in range(3)]
    (xx, xy, xz), (yx, yy, yz), (zx, zy, zz) = S
    N = [[xx + yy + zz, yz - zy, zx - xz, xy - yx],
         [yz - zy, xx - yy - zz, xy + yx, zx + xz],
         [zx - xz, xy + yx, -xx + yy - zz, yz + zy],
         [xy - yx, zx + xz, yz + zy, -xx - yy + zz]]
    w, x, y, z = jacobi_max_eigvec(N)
    R = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
         [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
         [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    rot = lambda p: [sum(R[i][j] * p[j] for j in range(3)) for i in range(3)]
    s = 1.0
    if with_scale:
        s = sum(sum(b[i] * r[i] for i in range(3)) for b, r in zip(B, map(rot, A))) / sum(sum(c * c for c in a) for a in A)
    t = [md[i] - s * rot(ms)[i] for i in range(3)]
    return lambda p: [s * rot(p)[i] + t[i] for i in range(3)], s

def surface_distance(p):
    q = [abs(p[0]) - HALF[0], abs(p[1]) - HALF[1], abs(p[2] - HALF[2]) - HALF[2]]
    if max(q) > 0: return math.sqrt(sum(max(c, 0) ** 2 for c in q))
    return -max(q)

def matmul(A, B):
    return [[sum(A[i][k] * B[k][j] for k in range(len(B))) for j in range(len(B[0]))] for i in range(len(A))]

def rigid_inverse(T):
    Rt = [[T[j][i] for j in range(3)] for i in range(3)]
    t = [-sum(Rt[i][j] * T[j][3] for j in range(3)) for i in range(3)]
    return [Rt[0] + [t[0]], Rt[1] + [t[1]], Rt[2] + [t[2]], [0, 0, 0, 1]]

def accuracy(centres_by_name, points, metric, first_left_from_object=None, first_name=None):
    # Trajectory: camera centres, rigid fit (RMS) and similarity fit (scale). Points, as
    # modeling/build_test.cc measures them: into the true object frame through the first view's
    # true pose (metric models); COLMAP's own model (no metric scale) with the similarity fit.
    names = [n for n in centres_by_name if n in gt]
    src = [centres_by_name[n] for n in names]; dst = [inv_centre(gt[n]) for n in names]
    rigid, _ = fit(src, dst, False)
    rms = math.sqrt(sum(sum((a - b) ** 2 for a, b in zip(rigid(p), q)) for p, q in zip(src, dst)) / len(src))
    sim, s = fit(src, dst, True)
    to_gt = sim
    if metric:
        M = matmul(rigid_inverse(gt[first_name]), first_left_from_object)
        to_gt = lambda p: [sum(M[i][j] * p[j] for j in range(3)) + M[i][3] for i in range(3)]
    d = sorted(surface_distance(to_gt(p)) for p in points)
    return len(names), (rms if metric else None), s, d[len(d) // 2] if d else float("nan")

rows = []
labels = {"ceres": "aerograsp, Ceres (stereo rig)",
          "colmap-triangulate-rig": "aerograsp + COLMAP point_triangulator + rig_bundle_adjuster (default)",
          "colmap-triangulate-ba": "aerograsp + COLMAP point_triangulator + bundle_adjuster",
          "colmap-mapper-rig": "aerograsp + COLMAP mapper + SVD scale + rig_bundle_adjuster",
          "colmap-mapper-svd": "aerograsp + COLMAP mapper + SVD scale"}
for name, label in labels.items():
    summary = json.load(open(os.path.join(work, name + ".json")))
    model = json.load(open(os.path.join(work, name + ".model.json")))
    centres = {v["name"]: inv_centre(v["cam_from_object"]) for v in model["views"]}
    r = model["rectification"]["left_rect_from_left_R"]
    left_from_rect = [[r[0], r[3], r[6], 0], [r[1], r[4], r[7], 0], [r[2], r[5], r[8], 0], [0, 0, 0, 1]]
    v = model["views"][0]
    T = v["cam_from_object"]
    T = [T[i:i + 4] for i in range(0, len(T), 4)] if not isinstance(T[0], list) else T
    T = T[:3] + [[0, 0, 0, 1]]
    pts = model["points_in_object"]
    n, rms, s, med = accuracy(centres, pts, True, matmul(left_from_rect, T), v["name"])
    t = summary["time_s"]
    rows.append((label, t["features"], t["matching"] + t["tracks"], t["bundle_adjustment"], t["total"],
                 n, len(pts), rms, abs(s - 1), med, "yes"))

ref = os.path.join(work, "colmap-reference")
t0, t1, t2, t3 = map(float, open(os.path.join(ref, "times")).read().split())
centres, lines = {}, [l for l in open(os.path.join(ref, "text", "images.txt")) if not l.startswith("#")]
for header in lines[0::2]:
    f = header.split()
    qw, qx, qy, qz, tx, ty, tz = map(float, f[1:8])
    R = [[1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)],
         [2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)],
         [2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)]]
    centres[os.path.basename(f[9])] = inv_centre([R[0] + [tx], R[1] + [ty], R[2] + [tz]])
pts = [list(map(float, l.split()[1:4])) for l in open(os.path.join(ref, "text", "points3D.txt")) if not l.startswith("#")]
n, _, s, med = accuracy(centres, pts, False)
rows.append(("COLMAP's own pipeline on the left images", t1 - t0, t2 - t1, t3 - t2, t3 - t0, n, len(pts), None, None, med,
             "no (scale %.4g)" % s))

print("| pipeline | features s | matching + tracks s | triangulation + BA s | total s | frames | points | trajectory RMS mm | scale error % | surface median mm | metric |")
print("|---|---|---|---|---|---|---|---|---|---|---|")
for r in rows:
    fmt = lambda v, k: "-" if v is None else ("%.2f" % (v * k))
    print("| %s | %.2f | %.2f | %.2f | %.2f | %d | %d | %s | %s | %s | %s |" % (
        r[0], r[1], r[2], r[3], r[4], r[5], r[6], fmt(r[7], 1e3), fmt(r[8], 100), fmt(r[9], 1e3), r[10]))
EOF
