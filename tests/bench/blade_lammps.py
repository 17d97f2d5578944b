#!/usr/bin/env python3
# The LAMMPS peer (issue 15, item 4): the problem of tests/bench/blade_yade.py — a box blade
# pressing the bonded 4,471-sphere stalk at mid-span between two box anvils, force-only bonds,
# linear contacts, Cundall local damping 0.2, dt 5e-7 s — set up in LAMMPS as a competent LAMMPS
# user would, and in cutface, on the same particles and bonds.
#
#   python3 tests/bench/blade_lammps.py [--out DIR] [--cutface target/release/cutface]
#                                       [--lmp LMP] [--mpirun MPIRUN] [--reuse]
#                                       [--timing-steps N] [--strengths S1,S2 (Pa)]
#
# prints "skipped: lammps not found" (exit 0) without a LAMMPS that has the BPM and GRANULAR
# packages (the Debian package, LAMMPS 2022-01, has no BPM: use the `lammps` wheel from PyPI,
# 2025-07, plus `mpich` for its MPI library; see docs/performance.md).
#
# How each part of the problem is written in LAMMPS (and what it cannot say exactly):
# - spheres: `atom_style bpm/sphere`, one atom type per stalk layer, density 1000 kg/m³;
# - bonds: `bond_style bpm/rotational smooth no`, one bond type per radius pair, normal and shear
#   springs Kr = kn, Ks = ks of the pair (Yade's Ip2 formula, the stiffnesses cutface is given),
#   bending and twisting stiffness 0 (force-only bonds), rest length = the distance at the first
#   step (stress-free, as in the other codes), critical forces Fcr = Fcs = σc·π·r_min².
#   SIMPLIFICATION 1: BPM breaks a bond when Fr/Fcr + |Fs|/Fcs (+ torque terms, here 0) > 1, a
#   linear interaction of tension and shear; cutface and Yade break when either alone passes its
#   strength. In pure tension or pure shear they agree; under combined load LAMMPS breaks first.
#   SIMPLIFICATION 2: BPM's shear spring follows the rotation of the bond's reference direction
#   (carried by the atoms' orientations), not the incremental shear displacement of Yade and
#   cutface; the two are equal for small rotations.
# - bonded pairs do not also touch (`special_bonds lj 0 1 1`: the bond is the contact, as in
#   Yade); a broken bond's pair becomes a contact;
# - contacts: `pair_style granular`, `hooke kn 0` (linear, undamped) with `linear_history ks 0 μ`
#   per type pair (μ 0.5), as the other codes;
# - the blade and the anvils: `region block … side out` (solid bodies: the spheres stay outside;
#   the blade's moving down at 0.2 m/s) with
#   `fix wall/gran/region` (hooke, the sphere–steel kn, ks of each layer's radius, μ 0.3), one fix
#   per wall and radius group; the blade force is the sum of its fix's per-atom contact forces;
# - integration `fix nve/bpm/sphere` and Cundall damping `fix damping/cundall 0.2 0.2` (the same
#   sign(v)·|F| law as Yade's NewtonIntegrator damping and cutface's local damping);
# - neighbour skin 5e-5 m (cutface's), lists checked every step.
# On 2 cores a LAMMPS user runs 2 MPI ranks (domain decomposition); the granular and BPM styles
# have no OPENMP variants. Both codes' work counts are printed: LAMMPS's neighbour pairs and
# bonds, cutface's pair list, touching pairs and bonds; the steps are the same.
import json
import math
import os
import re
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import blade_yade as by  # noqa: E402  (the shared problem, the cutface side and the comparison)

DENSITY = 1000.0
E_STEEL = 2.1e11


def pair_k(r1, r2):
    # Yade's Ip2 for equal moduli (the stiffness cutface is given): kn = 2E r1 r2 / (r1 + r2).
    k = 2.0 * by.E_TISSUE * r1 * r2 / (r1 + r2)
    return k, by.KS_RATIO * k


def box_k(r):
    k = 2.0 * by.E_TISSUE * E_STEEL * r / (by.E_TISSUE + E_STEEL)
    return k, by.KS_RATIO * k


def kn_table(radii_um):
    kn = {}
    rs = sorted(set(radii_um))
    for i, a in enumerate(rs):
        for b in rs[i:]:
            kn[("sph", a, b)] = pair_k(a * 1e-6, b * 1e-6)
        kn[("box", a)] = box_k(a * 1e-6)
    return kn


def write_data(path, parts, bonds, rtype):
    # rtype: radius (µm) -> index of the radius group (bond types are radius pairs).
    types = sorted({t for (_, t, *_r) in parts})
    by_id = {p[0]: p for p in parts}
    rs = sorted(rtype)
    bt = {}
    for i, a in enumerate(rs):
        for b in rs[i:]:
            bt[(a, b)] = len(bt) + 1
    lines = ["bonded stalk (cutface --write-geometry)", "",
             "%d atoms" % len(parts), "%d bonds" % len(bonds),
             "%d atom types" % len(types), "%d bond types" % len(bt), "",
             "-6e-3 6e-3 xlo xhi", "-6e-3 7e-3 ylo yhi", "-2e-3 28e-3 zlo zhi", "",
             "Atoms # bpm/sphere", ""]
    for (i, t, x, y, z, r, _fixed) in parts:
        lines.append("%d 1 %d %r %r %r %r %r" % (i, t, 2 * r, DENSITY, x, y, z))
    lines += ["", "Bonds", ""]
    for k, (a, b) in enumerate(bonds):
        ra, rb = sorted((round(by_id[a][5] * 1e6), round(by_id[b][5] * 1e6)))
        lines.append("%d %d %d %d" % (k + 1, bt[(ra, rb)], a, b))
    open(path, "w").write("\n".join(lines) + "\n")
    return types, bt


def write_input(path, data, parts, types, bt, sigma, steps, sample):
    # One radius per atom type (the layers), read from the particles.
    r_of_type = {}
    for (_, t, _x, _y, _z, r, _f) in parts:
        r_of_type[t] = round(r * 1e6)
    L = ["units si", "atom_style bpm/sphere", "boundary m m m", "newton on off",
         "comm_modify vel yes cutoff 1.2e-3", "atom_modify map array",
         "special_bonds lj 0 1 1 coul 1 1 1", "read_data %s" % data,
         "neighbor 5.0e-5 bin", "neigh_modify every 1 delay 0 check yes",
         "bond_style bpm/rotational smooth no"]
    for (ra, rb), k in sorted(bt.items(), key=lambda kv: kv[1]):
        kn, ks = pair_k(ra * 1e-6, rb * 1e-6)
        f = sigma * math.pi * (min(ra, rb) * 1e-6) ** 2
        L.append("bond_coeff %d %r %r 0 0 %r %r 1e30 1e30 0 0 0 0" % (k, kn, ks, f, f))
    L.append("pair_style granular")
    for i, a in enumerate(types):
        for b in types[i:]:
            kn, ks = pair_k(r_of_type[a] * 1e-6, r_of_type[b] * 1e-6)
            L.append("pair_coeff %d %d hooke %r 0 tangential linear_history %r 0 %r damping velocity"
                     % (a, b, kn, ks, by.MU_TISSUE))
    # Groups by radius for the wall coefficients.
    radii = sorted(set(r_of_type.values()))
    for r in radii:
        ts = " ".join(str(t) for t in types if r_of_type[t] == r)
        L.append("group r%d type %s" % (r, ts))
    L.append("variable yb equal -%r*step*dt" % by.SPEED)
    b = by.BLADE
    (cx, cy, cz), (hx, hy, hz) = b["centre"], b["half"]
    L.append("region blade block %r %r %r %r %r %r side out move NULL v_yb NULL units box"
             % (cx - hx, cx + hx, cy - hy, cy + hy, cz - hz, cz + hz))
    for k, a in enumerate(by.ANVILS):
        (cx, cy, cz), (hx, hy, hz) = a["centre"], a["half"]
        L.append("region anvil%d block %r %r %r %r %r %r side out units box"
                 % (k, cx - hx, cx + hx, cy - hy, cy + hy, cz - hz, cz + hz))
    # The same box, side in, only to count the sphere centres inside the blade.
    (cx, cy, cz), (hx, hy, hz) = b["centre"], b["half"]
    L.append("region bladein block %r %r %r %r %r %r side in move NULL v_yb NULL units box"
             % (cx - hx, cx + hx, cy - hy, cy + hy, cz - hz, cz + hz))
    L.append("variable inb atom rmask(bladein)")
    L.append("compute nin all reduce sum v_inb")
    L.append("variable nin equal c_nin")
    blade_fixes = []
    for w in ["blade"] + ["anvil%d" % k for k in range(len(by.ANVILS))]:
        for r in radii:
            kn, ks = box_k(r * 1e-6)
            fid = "w%s%d" % (w, r)
            L.append("fix %s r%d wall/gran/region granular hooke %r 0 tangential linear_history "
                     "%r 0 %r damping velocity region %s contacts" % (fid, r, kn, ks, by.MU_STEEL, w))
            if w == "blade":
                blade_fixes.append(fid)
    for fid in blade_fixes:
        L.append("compute c%s all reduce sum f_%s[3]" % (fid, fid))
    L.append("variable fb equal -(%s)" % "+".join("c_c%s" % f for f in blade_fixes))
    L.append("variable t equal step*dt")
    L += ["fix integ all nve/bpm/sphere", "fix damp all damping/cundall 0.2 0.2",
          "timestep %r" % by.DT,
          'fix out all print %d "${t} ${fb} ${nin}" file force.txt screen no title "t fy inside"'
          % sample,
          "thermo_style custom step bonds v_fb v_nin", "thermo %d" % max(steps // 10, 1),
          "thermo_modify lost ignore",
          "run %d" % steps,
          'print "END bonds $(bonds)"']
    open(path, "w").write("\n".join(L) + "\n")


def run_lammps(lmp, mpirun, out, parts, bonds, sigma, steps, procs, tag):
    d = os.path.join(out, "lammps_%s" % tag)
    res = os.path.join(d, "result.json")
    if by.REUSE and os.path.exists(res):
        return json.load(open(res))
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    rtype = sorted({round(p[5] * 1e6) for p in parts})
    types, bt = write_data(os.path.join(d, "stalk.data"), parts, bonds, rtype)
    write_input(os.path.join(d, "in.blade"), "stalk.data", parts, types, bt, sigma, steps,
                by.SAMPLE)
    cmd = [lmp, "-in", "in.blade", "-log", "log.lammps"]
    if procs > 1:
        cmd = [mpirun, "-np", str(procs)] + cmd
    p = subprocess.run(cmd, cwd=d, capture_output=True, text=True)
    log = p.stdout + p.stderr
    open(os.path.join(d, "screen.txt"), "w").write(log)
    if p.returncode != 0:
        raise RuntimeError("lammps failed in %s: %s" % (d, log[-2000:]))
    m = re.search(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", log)
    neigh = re.search(r"Total # of neighbors = (\d+)", log)
    end_bonds = re.search(r"END bonds (\d+)", log)
    samples, inside = [], []
    for line in open(os.path.join(d, "force.txt")):
        if line.startswith("#") or line.startswith("t "):
            continue
        t, f, n = line.split()
        samples.append((float(t), float(f)))
        inside.append((float(t), int(float(n))))
    first_in = next((t for t, n in inside if n > 0), None)
    r = dict(samples=samples, inside_max=max((n for _, n in inside), default=0),
             inside_first_travel_mm=(first_in * by.SPEED - by.GAP) * 1e3 if first_in else None,
             wall_s=float(m.group(1)), procs=int(m.group(2)),
             steps=int(m.group(3)), atoms=int(m.group(4)),
             neighbours=int(neigh.group(1)) if neigh else None,
             bonds_initial=len(bonds), bonds_intact=int(end_bonds.group(1)) if end_bonds else None)
    r["particle_steps_per_s"] = r["steps"] * r["atoms"] / r["wall_s"]
    json.dump(r, open(res, "w"))
    return r


def main():
    argv = sys.argv[1:]
    out = "blade-lammps-out"
    exe = "target/release/cutface"
    lmp = shutil.which("lmp")
    mpirun = None
    strengths = list(by.STRENGTHS)
    timing_steps = by.TIMING_STEPS
    while argv:
        a = argv.pop(0)
        if a == "--out":
            out = argv.pop(0)
        elif a == "--cutface":
            exe = argv.pop(0)
        elif a == "--lmp":
            lmp = argv.pop(0)
        elif a == "--mpirun":
            mpirun = argv.pop(0)
        elif a == "--reuse":
            by.REUSE = True
        elif a == "--timing-steps":
            timing_steps = int(argv.pop(0))
        elif a == "--strengths":
            strengths = [float(v) for v in argv.pop(0).split(",")]
        else:
            print("blade_lammps.py: unknown option %s" % a, file=sys.stderr)
            return 2
    if lmp is None:
        print("skipped: lammps not found (give --lmp; it needs the BPM and GRANULAR packages)")
        return 0
    h = subprocess.run([lmp, "-h"], capture_output=True, text=True).stdout
    if "bpm/rotational" not in h or "wall/gran/region" not in h:
        print("skipped: %s has no bpm/rotational bond style or wall/gran/region fix (LAMMPS "
              "older than 2022-02, or built without BPM/GRANULAR)" % lmp)
        return 0
    version = re.search(r"Large-scale Atomic/Molecular Massively Parallel Simulator - ([^\n]+)", h)
    mpirun = mpirun or os.path.join(os.path.dirname(lmp), "mpirun")
    os.makedirs(out, exist_ok=True)
    geo = os.path.join(out, "geo")
    if not (by.REUSE and os.path.exists(os.path.join(geo, "bonds.txt"))):
        shutil.rmtree(geo, ignore_errors=True)
        subprocess.run([exe, "simulate", "--config", "fixtures/scenarios/blade_yade_stalk.toml",
                        "--write-geometry", "--out", geo], check=True, stdout=subprocess.DEVNULL)
    parts, bonds = by.read_geometry(geo)
    kn = kn_table([round(p[5] * 1e6) for p in parts])
    steps = int(round((by.TRAVEL + by.GAP) / by.SPEED / by.DT))
    print("LAMMPS %s (%s); the problem of blade_yade.py: %d spheres, %d bonds, %d steps of %g s"
          % (version.group(1).strip() if version else "?", lmp, len(parts), len(bonds), steps,
             by.DT), flush=True)
    results = []
    for k, sigma in enumerate(strengths):
        lm = run_lammps(lmp, mpirun, out, parts, bonds, sigma, steps, 1, "s%d" % k)
        c = by.run_cutface(exe, out, kn, sigma, steps, 1, "s%d" % k)
        # by.compare(reference, other): LAMMPS is the reference here.
        cmp_ = by.compare(by.curve(lm["samples"]), by.curve(c["samples"]))
        cmp_["sigma_pa"] = sigma
        results.append(dict(sigma_pa=sigma, lammps=lm["samples"], cutface=c["samples"],
                            compare=cmp_))
        r = c["summary"]
        print("σc = %.3g Pa: LAMMPS peak %.2f N at %.2f mm, cutface %.2f N at %.2f mm (peak %+.1f %%, "
              "travel %+.2f mm); pre-peak (25 %% of peak → peak, %d points) worst %+.1f %% at "
              "%.2f mm, mean |diff| %.1f %%; bonds broken LAMMPS %s, cutface %s"
              % (sigma, cmp_["peak_yade_n"], cmp_["travel_yade_mm"], cmp_["peak_cutface_n"],
                 cmp_["travel_cutface_mm"], 100 * cmp_["peak_diff"], cmp_["travel_diff_mm"],
                 cmp_["prepeak_points"], 100 * cmp_["prepeak_worst"],
                 cmp_["prepeak_worst_at_mm"], 100 * cmp_["prepeak_mean_abs"],
                 lm["bonds_initial"] - lm["bonds_intact"] if lm["bonds_intact"] is not None else "?",
                 by.find(r, "bonds_broken")), flush=True)
        print("  sphere centres inside the blade: LAMMPS up to %d (first at %s mm of travel); "
              "cutface up to %s" % (lm["inside_max"],
                                    "%.2f" % lm["inside_first_travel_mm"]
                                    if lm["inside_first_travel_mm"] is not None else "—",
                                    by.find(r, "particles_inside_tools_max")), flush=True)
        print("  work at the end: LAMMPS %s neighbour pairs (half list, skin 5e-5 m), %s bonds; "
              "cutface pair list %s, %s touching pairs, %s wall contacts, %s bonds"
              % (lm["neighbours"], lm["bonds_intact"], by.find(r, "pair_list_end"),
                 by.find(r, "contacts_end"), by.find(r, "wall_contacts_end"),
                 by.find(r, "bonds_initial") - by.find(r, "bonds_broken")), flush=True)
    print("speed (%d steps, %d particles; alternating LAMMPS, cutface; 1, 2, 1, 2 threads — "
          "LAMMPS with as many MPI ranks):" % (timing_steps, len(parts)), flush=True)
    speed = []
    for k, threads in enumerate((1, 2, 1, 2)):
        lm = run_lammps(lmp, mpirun, out, parts, bonds, strengths[0], timing_steps, threads,
                        "t%d" % k)
        c = by.run_cutface(exe, out, kn, strengths[0], timing_steps, threads, "t%d" % k)
        cw = by.find(c["summary"], "wall_s")
        cps = by.find(c["summary"], "particle_steps_per_s")
        speed.append(dict(threads=threads, lammps=lm["particle_steps_per_s"], cutface=cps))
        print("  %d thread(s): LAMMPS %.2f s (loop), %.3g particle-steps/s; cutface %.2f s, %.3g "
              "particle-steps/s; ratio %.2f×" % (threads, lm["wall_s"], lm["particle_steps_per_s"],
                                                 cw, cps, cps / lm["particle_steps_per_s"]),
              flush=True)
    json.dump(dict(runs=results, speed=speed), open(os.path.join(out, "blade_lammps.json"), "w"),
              indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
