#!/usr/bin/env python3
# The Yade agreement (issue 15, "Done when", first bullet): a box blade pressing a bonded stalk
# between two anvils, in Yade 2023 and in cutface, on the same particles and bonds, the same
# dt, force-only bonds, linear contacts, Cundall local damping 0.2.
#
#   python3 tests/bench/blade_yade.py [--out DIR] [--cutface target/release/cutface]
#                                     [--reuse] [--timing-steps N] [--strengths S1,S2 (Pa)]
#                                     [--travel M (m)]
#
# prints "skipped: yade not installed" (exit 0) without Yade. Steps:
# 1. cutface writes the stalk (fixtures/scenarios/blade_yade_stalk.toml: 5.5 mm × 26 mm along
#    +z, 4,471 spheres) and its bonds to DIR/geo/particles.txt and bonds.txt
#    (`cutface simulate --write-geometry`); both codes read these files.
# 2. Yade (`yade -j1 -n -x blade_yade.py yade ...`, this file): CohFrictMat spheres, the bonds
#    made by hand from the file (createInteraction), each stress-free at its formation distance
#    (unp = the initial penetration), force-only (momentRotationLaw off), strengths matched to
#    cutface's σc·πR_B² (Yade's is cohesion·rmin², so cohesion = π σc, R_B = rmin), fragile,
#    no friction term in the shear strength (cohesionDisablesFriction); three `box` bodies
#    (Ig2_Box_Sphere_ScGeom6D); NewtonIntegrator(damping=0.2). It reports the kn and ks of its
#    interactions per radius pair, which cutface then uses per material pair.
# 3. cutface on the same files: `contact_law = "linear"`, `[[contacts.pairs]]` with Yade's kn/ks
#    for each layer pair and for each layer against the steel boxes, bond classes with
#    k̄n = kn/(πR_B²), `criterion = "force"`, `moments = false`, local damping 0.2, no dashpots.
# 4. The blade's force against its travel from both; the script prints the pre-peak
#    differences, the peaks and their travels, at two bond strengths, and the interaction
#    counts, wall time and particle-steps/s of each code at 1 and 2 threads, run alternately.
#    The force–displacement plot is DIR/blade_yade.png.
import json
import math
import os
import shutil
import subprocess
import sys
import time

E_TISSUE = 1.6e7      # Pa: Yade's kn = E·r for equal spheres (2E r1 r2/(r1+r2))
KS_RATIO = 0.4        # Yade's `poisson` is ks/kn
MU_TISSUE, MU_STEEL = 0.5, 0.3
DT = 5.0e-7           # s, both codes
SPEED = 0.2           # m/s, blade down (−y)
TRAVEL = 4.0e-3       # m of blade travel after first contact
GAP = 0.1e-3          # m between the blade and the stalk at t = 0
SAMPLE = 200          # steps between force samples
STRENGTHS = [3.0e5, 7.0e5]     # Pa, σc = τc: two strengths at which the stalk fails within the
                               # travel (at the calibrated 1.352 MPa neither code breaks a bond in 4 mm)
R_STALK = 2.75e-3
BLADE = dict(centre=(0.0, R_STALK + GAP + 1.0e-3, 13.0e-3), half=(4.5e-3, 1.0e-3, 0.5e-3))
ANVILS = [dict(centre=(0.0, -R_STALK - 1.0e-3, z), half=(4.5e-3, 1.0e-3, 1.0e-3))
          for z in (2.0e-3, 24.0e-3)]
TIMING_STEPS = 4000


def read_geometry(geo):
    parts = []
    with open(os.path.join(geo, "particles.txt")) as f:
        next(f)
        for line in f:
            i, t, x, y, z, r, fixed = line.split()
            parts.append((int(i), int(t), float(x), float(y), float(z), float(r), int(fixed)))
    bonds = []
    with open(os.path.join(geo, "bonds.txt")) as f:
        next(f)
        for line in f:
            a, b = line.split()
            bonds.append((int(a), int(b)))
    return parts, bonds


# ----------------------------------------------------------------------------- Yade side
def yade_main(args):
    from yade import utils
    geo, out_json, sigma, steps = args[0], args[1], float(args[2]), int(args[3])
    parts, bonds = read_geometry(geo)
    stalk = O.materials.append(CohFrictMat(
        young=E_TISSUE, poisson=KS_RATIO, density=1000.0, frictionAngle=math.atan(MU_TISSUE),
        isCohesive=True, normalCohesion=0.0, shearCohesion=0.0, momentRotationLaw=False,
        fragile=True, label="stalk"))
    steel = O.materials.append(CohFrictMat(
        young=2.1e11, poisson=KS_RATIO, density=7850.0, frictionAngle=math.atan(MU_STEEL),
        isCohesive=False, momentRotationLaw=False, label="steel"))
    ids = {}
    for (i, t, x, y, z, r, fixed) in parts:
        b = utils.sphere((x, y, z), r, material=stalk)
        if fixed:
            b.state.blockedDOFs = "xyzXYZ"
        ids[i] = O.bodies.append(b)
    blade = O.bodies.append(utils.box(BLADE["centre"], BLADE["half"], fixed=True, material=steel))
    O.bodies[blade].state.vel = Vector3(0, -SPEED, 0)
    for a in ANVILS:
        O.bodies.append(utils.box(a["centre"], a["half"], fixed=True, material=steel))
    O.engines = [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Box_Aabb()], verletDist=-0.2),
        InteractionLoop(
            [Ig2_Sphere_Sphere_ScGeom6D(), Ig2_Box_Sphere_ScGeom6D()],
            [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=False,
                                                      setCohesionOnNewContacts=False)],
            [Law2_ScGeom6D_CohFrictPhys_CohesionMoment(useIncrementalForm=True,
                                                       always_use_moment_law=False)]),
        NewtonIntegrator(damping=0.2, gravity=(0, 0, 0)),
    ]
    O.dt = DT
    # The bonds of the file, stress-free at formation (unp = the initial penetration, < 0 for
    # a gap), force-only, strength σc·π·rmin² in tension and shear.
    for (a, b) in bonds:
        i = utils.createInteraction(ids[a], ids[b])
        rmin = min(O.bodies[ids[a]].shape.radius, O.bodies[ids[b]].shape.radius)
        p = i.phys
        p.cohesionBroken = False
        p.initCohesion = False
        p.unp = i.geom.penetrationDepth
        p.unpMax = -1.0
        p.fragile = True
        p.cohesionDisablesFriction = True
        p.momentRotationLaw = False
        p.normalAdhesion = sigma * math.pi * rmin ** 2
        p.shearAdhesion = sigma * math.pi * rmin ** 2
    kn = {}
    samples = []
    t0 = time.time()
    done = 0
    while done < steps:
        n = min(SAMPLE, steps - done)
        O.run(n, True)
        done += n
        f = O.forces.f(blade)
        samples.append((O.time, f[1]))
        for i in O.interactions:
            if not i.isReal:
                continue
            b1, b2 = O.bodies[i.id1], O.bodies[i.id2]
            box = isinstance(b1.shape, Box) or isinstance(b2.shape, Box)
            sph = [b for b in (b1, b2) if isinstance(b.shape, Sphere)]
            key = ("box", round(sph[0].shape.radius * 1e6)) if box else \
                ("sph",) + tuple(sorted(round(s.shape.radius * 1e6) for s in sph))
            if key not in kn:
                kn[key] = (i.phys.kn, i.phys.ks)
    wall = time.time() - t0
    cohesive = sum(1 for i in O.interactions
                   if i.isReal and isinstance(i.phys, CohFrictPhys) and not i.phys.cohesionBroken)
    real = O.interactions.countReal()
    json.dump(dict(samples=samples, kn=[[list(k), v] for k, v in kn.items()],
                   bonds_initial=len(bonds), bonds_intact=cohesive, real=real,
                   contacts=real - cohesive, total=len(O.interactions),
                   threads=O.numThreads, steps=steps, wall_s=wall,
                   particle_steps_per_s=steps * len(parts) / wall), open(out_json, "w"))


# -------------------------------------------------------------------------- cutface side
def cutface_scenario(kn, sigma, steps, threads):
    # kn: {("sph", r1um, r2um): (kn, ks), ("box", rum): (kn, ks)} as read from Yade.
    layer_r = {"el1": 250, "el2": 250, "ip": 225}
    lines = [
        "[simulation]", 'contact_law = "linear"', "dt_s = %r" % DT, "viscous_damping = false",
        "local_damping = 0.2", "threads = %d" % threads, "end_time_s = %r" % (steps * DT),
        "skin_m = 5.0e-5", "",
        "[geometry]", 'file = "geo/particles.txt"', 'format = "table"',
        'bonds_file = "geo/bonds.txt"', "",
    ]
    for m in ("el1", "el2", "ip"):
        lines += ["[materials.%s]" % m, "friction = %r" % MU_TISSUE, "rolling_friction = 0.0",
                  "restitution = 1.0", ""]
    lines += ["[materials.tool]", "friction = %r" % MU_STEEL, "rolling_friction = 0.0",
              "restitution = 1.0", ""]
    lines += ["[bonds]", 'criterion = "force"', "moments = false", ""]
    classes = {"el_el": (250, 250), "el_ip": (250, 225), "ip_ip": (225, 225)}
    for c, (ra, rb) in classes.items():
        k, ks = kn[("sph",) + tuple(sorted((ra, rb)))]
        area = math.pi * (min(ra, rb) * 1e-6) ** 2
        lines += ["[bonds.%s]" % c, "normal_stiffness_n_m3 = %r" % (k / area),
                  "shear_stiffness_n_m3 = %r" % (ks / area),
                  "normal_strength_pa = %r" % sigma, "shear_strength_pa = %r" % sigma, ""]
    names = list(layer_r)
    for ia, a in enumerate(names):
        for b in names[ia:]:
            k, ks = kn[("sph",) + tuple(sorted((layer_r[a], layer_r[b])))]
            lines += ["[[contacts.pairs]]", 'materials = ["%s", "%s"]' % (a, b),
                      "params = { normal_stiffness_n_m = %r, shear_stiffness_n_m = %r }" % (k, ks), ""]
        k, ks = kn[("box", layer_r[a])]
        lines += ["[[contacts.pairs]]", 'materials = ["%s", "tool"]' % a,
                  "params = { normal_stiffness_n_m = %r, shear_stiffness_n_m = %r }" % (k, ks), ""]
    walls = [("blade", BLADE, -SPEED)] + [("anvil%d" % k, a, 0.0) for k, a in enumerate(ANVILS)]
    for name, w, v in walls:
        lines += ["[[walls]]", 'name = "%s"' % name, 'shape = "box"',
                  "half_extents_m = [%r, %r, %r]" % w["half"],
                  "motion = { position_m = [%r, %r, %r], velocity_m_s = [0.0, %r, 0.0] }"
                  % (w["centre"] + (v,)), ""]
    lines += ["[output]", "force_interval_s = %r" % (SAMPLE * DT), "snapshots = 0", "vtp = false", ""]
    return "\n".join(lines)


def with_box_fallback(kn):
    # A radius that never touched a box in Yade gets Yade's formula for it (Ip2 with the box's
    # refR taken as the sphere's: kn = 2 Ea r Eb r / (Ea r + Eb r), ks = kn·ratio).
    kn = dict(kn)
    e_s = 2.1e11
    for r in (225, 250):
        if ("box", r) not in kn:
            k = 2 * E_TISSUE * e_s * r * 1e-6 / (E_TISSUE + e_s)
            kn[("box", r)] = (k, KS_RATIO * k)
    return kn


REUSE = False   # --reuse: keep the runs already in DIR (an interrupted bench goes on)


def run_cutface(exe, out, kn, sigma, steps, threads, tag):
    kn = with_box_fallback(kn)
    path = os.path.join(out, "blade_%s.toml" % tag)
    open(path, "w").write(cutface_scenario(kn, sigma, steps, threads))
    run_dir = os.path.join(out, "cutface_%s" % tag)
    if not (REUSE and os.path.exists(os.path.join(run_dir, "summary.json"))):
        shutil.rmtree(run_dir, ignore_errors=True)
        subprocess.run([exe, "simulate", "--config", path, "--out", run_dir,
                        "--threads", str(threads)], check=True, stdout=subprocess.DEVNULL)
    rows = [l.strip().split(",") for l in open(os.path.join(run_dir, "force.csv"))]
    head = rows[0]
    t, fy = head.index("time_s"), head.index("blade_fy_n")
    samples = [(float(r[t]), float(r[fy])) for r in rows[1:]]
    s = json.load(open(os.path.join(run_dir, "summary.json")))
    run = s.get("result", s).get("run", s.get("run", {}))
    return dict(samples=samples, summary=s, run=run)


def find(d, key):
    if isinstance(d, dict):
        if key in d:
            return d[key]
        for v in d.values():
            r = find(v, key)
            if r is not None:
                return r
    return None


def run_yade(out, geo, sigma, steps, threads, tag):
    path = os.path.join(out, "yade_%s.json" % tag)
    if REUSE and os.path.exists(path):
        return json.load(open(path))
    subprocess.run(["yade", "-j%d" % threads, "-n", "-x", os.path.abspath(__file__), "yade",
                    geo, path, repr(sigma), str(steps)],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return json.load(open(path))


def curve(samples):
    # travel from the blade's first contact (the gap closes at GAP / SPEED), force N.
    return [((t * SPEED - GAP), f) for t, f in samples]


def interp(c, x):
    for (x0, f0), (x1, f1) in zip(c, c[1:]):
        if x0 <= x <= x1:
            return f0 + (f1 - f0) * (x - x0) / (x1 - x0) if x1 > x0 else f0
    return None


def peak(c):
    # The peak of the force averaged over 0.1 mm of travel (single bond failures are ragged).
    w = 0.1e-3
    best = (0.0, 0.0)
    for x, _ in c:
        vals = [f for xx, f in c if x - w / 2 <= xx <= x + w / 2]
        m = sum(vals) / len(vals)
        if m > best[0]:
            best = (m, x)
    return best


def compare(cy, cc):
    py, xy = peak(cy)
    pc, xc = peak(cc)
    # Pre-peak: from 25 % of the peak to the earlier peak, every 0.05 mm.
    x_lo = next(x for x, f in cy if f >= 0.25 * py)
    x_hi = min(xy, xc)
    diffs = []
    x = x_lo
    while x <= x_hi:
        a, b = interp(cy, x), interp(cc, x)
        if a and b:
            diffs.append((x, (b - a) / a))
        x += 0.05e-3
    worst = max(diffs, key=lambda d: abs(d[1])) if diffs else (0, 0)
    return dict(peak_yade_n=py, travel_yade_mm=xy * 1e3, peak_cutface_n=pc,
                travel_cutface_mm=xc * 1e3, peak_diff=(pc - py) / py,
                travel_diff_mm=(xc - xy) * 1e3, prepeak_worst=worst[1],
                prepeak_worst_at_mm=worst[0] * 1e3, prepeak_points=len(diffs),
                prepeak_mean_abs=sum(abs(d) for _, d in diffs) / max(len(diffs), 1))


def plot(out):
    # The force–displacement plot, DIR/blade_yade.png (matplotlib; the system Python's when
    # this one has none).
    try:
        import matplotlib
    except ImportError:
        if os.path.exists("/usr/bin/python3") and sys.executable != "/usr/bin/python3":
            subprocess.run(["/usr/bin/python3", os.path.abspath(__file__), "plot", out])
        else:
            print("no matplotlib: no plot")
        return
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    runs = json.load(open(os.path.join(out, "blade_yade_curves.json")))
    fig, axes = plt.subplots(1, len(runs), figsize=(6 * len(runs), 4.5), squeeze=False)
    for ax, r in zip(axes[0], runs):
        for name, s in (("Yade 2023", r["yade"]), ("cutface", r["cutface"])):
            cv = curve(s)
            ax.plot([x * 1e3 for x, _ in cv], [f for _, f in cv], label=name)
        ax.set_title("box blade, two anvils: σc = τc = %.3g MPa" % (r["sigma_pa"] / 1e6))
        ax.set_xlabel("blade travel after contact (mm)")
        ax.set_ylabel("blade force (N)")
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(out, "blade_yade.png"), dpi=110)
    print("plot: %s" % os.path.join(out, "blade_yade.png"))


def main():
    global REUSE, TIMING_STEPS, STRENGTHS, TRAVEL
    argv = sys.argv[1:]
    out = "blade-yade-out"
    exe = "target/release/cutface"
    while argv:
        a = argv.pop(0)
        if a == "--out":
            out = argv.pop(0)
        elif a == "--cutface":
            exe = argv.pop(0)
        elif a == "--reuse":
            REUSE = True
        elif a == "--timing-steps":
            TIMING_STEPS = int(argv.pop(0))
        elif a == "--strengths":
            STRENGTHS = [float(v) for v in argv.pop(0).split(",")]
        elif a == "--travel":
            TRAVEL = float(argv.pop(0))
        else:
            print("blade_yade.py: unknown option %s" % a, file=sys.stderr)
            return 2
    if shutil.which("yade") is None:
        print("skipped: yade not installed")
        return 0
    os.makedirs(out, exist_ok=True)
    geo = os.path.join(out, "geo")
    if not (REUSE and os.path.exists(os.path.join(geo, "bonds.txt"))):
        shutil.rmtree(geo, ignore_errors=True)
        subprocess.run([exe, "simulate", "--config", "fixtures/scenarios/blade_yade_stalk.toml",
                        "--write-geometry", "--out", geo], check=True)
    steps = int(round((TRAVEL + GAP) / SPEED / DT))
    results = []
    for k, sigma in enumerate(STRENGTHS):
        y = run_yade(out, geo, sigma, steps, 1, "s%d" % k)
        kn = {tuple(int(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v
                    for v in key): tuple(val) for key, val in y["kn"]}
        c = run_cutface(exe, out, kn, sigma, steps, 1, "s%d" % k)
        cmp_ = compare(curve(y["samples"]), curve(c["samples"]))
        cmp_["sigma_pa"] = sigma
        results.append((sigma, y, c, cmp_))
        print("σc = %.3g Pa: Yade peak %.2f N at %.2f mm, cutface %.2f N at %.2f mm "
              "(peak %+.1f %%, travel %+.2f mm); pre-peak (25 %% of peak → peak, %d points) "
              "worst %+.1f %% at %.2f mm, mean |diff| %.1f %%"
              % (sigma, cmp_["peak_yade_n"], cmp_["travel_yade_mm"], cmp_["peak_cutface_n"],
                 cmp_["travel_cutface_mm"], 100 * cmp_["peak_diff"], cmp_["travel_diff_mm"],
                 cmp_["prepeak_points"], 100 * cmp_["prepeak_worst"], cmp_["prepeak_worst_at_mm"],
                 100 * cmp_["prepeak_mean_abs"]), flush=True)
        ok = (abs(cmp_["peak_diff"]) <= 0.10 and abs(cmp_["travel_diff_mm"]) <= 0.3
              and abs(cmp_["prepeak_worst"]) <= 0.10)
        print("  within the issue's bounds (pre-peak ≤ 10 %%, peak ≤ 10 %% at ±0.3 mm): %s"
              % ("yes" if ok else "NO"), flush=True)
        r = c["summary"]
        print("  interactions at the end: Yade %d real (%d bonds + %d contacts), %d in total incl. "
              "virtual; cutface %d bonds + %d touching pairs + %d wall contacts (pair list %d); "
              "bonds broken: Yade %d, cutface %s; particles inside tools: cutface %s (max %s)"
              % (y["real"], y["bonds_intact"], y["contacts"], y["total"],
                 find(r, "bonds_initial") - find(r, "bonds_broken"), find(r, "contacts_end"),
                 find(r, "wall_contacts_end"), find(r, "pair_list_end"),
                 y["bonds_initial"] - y["bonds_intact"], find(r, "bonds_broken"),
                 find(r, "particles_inside_tools"), find(r, "particles_inside_tools_max")),
              flush=True)
    kn_used = {tuple(int(v) if isinstance(v, (int, float)) else v for v in key): tuple(val)
               for key, val in results[0][1]["kn"]}
    print("Yade kn, ks (N/m) used for cutface's pairs: " + ", ".join(
        "%s %.4g/%.4g" % ("-".join(str(p) for p in k), v[0], v[1]) for k, v in sorted(kn_used.items(), key=str)))
    # Speed: the first TIMING_STEPS steps of the weaker case, alternately, 1 and 2 threads.
    print("speed (%d steps, %d particles; alternating yade, cutface; 1, 2, 1, 2 threads):"
          % (TIMING_STEPS, 4471))
    for k, threads in enumerate((1, 2, 1, 2)):
        y = run_yade(out, geo, STRENGTHS[0], TIMING_STEPS, threads, "t%d" % k)
        c = run_cutface(exe, out, kn_used, STRENGTHS[0], TIMING_STEPS, threads, "t%d" % k)
        cw = find(c["summary"], "wall_s")
        cps = find(c["summary"], "particle_steps_per_s")
        print("  %d thread(s): Yade %.2f s, %.3g particle-steps/s; cutface %.2f s, %.3g "
              "particle-steps/s; ratio %.2f×" % (threads, y["wall_s"], y["particle_steps_per_s"],
                                                 cw, cps, cps / y["particle_steps_per_s"]),
              flush=True)
    json.dump([dict(sigma_pa=r[0], yade=r[1]["samples"], cutface=r[2]["samples"])
               for r in results], open(os.path.join(out, "blade_yade_curves.json"), "w"))
    plot(out)
    json.dump([r[3] for r in results], open(os.path.join(out, "blade_yade.json"), "w"), indent=1)
    return 0


if len(sys.argv) > 1 and sys.argv[1] == "yade":
    yade_main(sys.argv[2:])
    sys.exit(0)
elif len(sys.argv) > 2 and sys.argv[1] == "plot":
    plot(sys.argv[2])
elif __name__ == "__main__":
    sys.exit(main())
