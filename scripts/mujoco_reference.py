#!/usr/bin/env python3
"""Reference values from MuJoCo itself for tests/mujoco_fidelity.rs.

Writes tests/data/mujoco_reference.json:
  - `curves`: mju_muscleGain and mju_muscleBias at (length, velocity) over every piece of the
    curves, for random parameter sets;
  - `dynamics`: mju_muscleDynamics at random and boundary (ctrl, act) and dynprm;
  - `rests`: the rest angles of examples/models/{one,two}_dof_mujoco.toml built in MuJoCo (the
    same geometry as site tendons, the same muscle parameters), with and without gravity, found
    by Newton's method on MuJoCo's own generalized forces (qfrc_actuator - qfrc_bias at zero
    velocity, activations settled: act = ctrl); each length range is the tendon's shortest and
    longest length over the joint limits by MuJoCo's tendon lengths on a grid. Only rests inside
    the limits and stable are kept.

Run from the repository root:  pip install mujoco==4.2.0 && python3 scripts/mujoco_reference.py
"""

import json
import math
import random
import tomllib

import mujoco
import numpy as np

DEFAULTS = dict(range=[0.75, 1.05], force=-1.0, scale=200.0, lmin=0.5, lmax=1.6, vmax=1.5,
                fpmax=1.3, fvmax=1.2)


def prm_of(p):
    return np.array([p["range"][0], p["range"][1], p["force"], p["scale"], p["lmin"], p["lmax"],
                     p["vmax"], p["fpmax"], p["fvmax"]], dtype=float)


def curves(rng):
    rows = []
    for i in range(120):
        p = dict(DEFAULTS)
        p["range"] = sorted([rng.uniform(0.3, 1.2), rng.uniform(0.3, 1.2)])
        if p["range"][1] - p["range"][0] < 0.05:
            p["range"][1] = p["range"][0] + 0.3
        p["force"] = rng.choice([-1.0, rng.uniform(1.0, 500.0)])
        p["scale"] = rng.uniform(10.0, 400.0)
        p["lmin"] = rng.uniform(0.1, 0.95)
        p["lmax"] = rng.uniform(1.05, 2.5)
        p["vmax"] = rng.uniform(0.2, 5.0)
        p["fpmax"] = rng.uniform(0.0, 3.0)
        p["fvmax"] = rng.uniform(1.0, 2.5)
        acc0 = rng.uniform(0.1, 20.0)
        lo = rng.uniform(0.05, 0.5)
        lengthrange = [lo, lo + rng.uniform(0.02, 0.5)]
        L0 = (lengthrange[1] - lengthrange[0]) / (p["range"][1] - p["range"][0])
        # Normalised lengths over every piece of FL and FP, velocities over every piece of FV.
        for k in range(6):
            L = rng.uniform(p["lmin"] - 0.2, p["lmax"] + 0.4) if k else 1.0
            length = lengthrange[0] + (L - p["range"][0]) * L0
            V = rng.uniform(-1.5, p["fvmax"] - 1.0 + 0.5) if k != 1 else 0.0
            velocity = V * L0 * p["vmax"]
            g = mujoco.mju_muscleGain(length, velocity, np.array(lengthrange), acc0, prm_of(p))
            b = mujoco.mju_muscleBias(length, np.array(lengthrange), acc0, prm_of(p))
            rows.append(dict(params=p, acc0=acc0, lengthrange=lengthrange, length=length,
                             velocity=velocity, gain=g, bias=b))
    return rows


def dynamics(rng):
    rows = []
    for i in range(400):
        tau_act, tau_deact = rng.uniform(0.002, 0.1), rng.uniform(0.005, 0.3)
        smooth = 0.0 if i % 3 == 0 else rng.uniform(0.0, 1.0)
        ctrl = rng.uniform(-0.3, 1.3)
        act = rng.uniform(-0.1, 1.1) if i % 5 else ctrl
        dynprm = np.array([tau_act, tau_deact, smooth])
        rows.append(dict(timeconst=[tau_act, tau_deact], tausmooth=smooth, ctrl=ctrl, act=act,
                         value=float(mujoco.mju_muscleDynamics(ctrl, act, dynprm))))
    return rows


def mjcf(spec, lengthranges, gravity):
    """The arm of a model file as MJCF: hinge joints about z, site tendons, muscle actuators."""
    parents = {j["child"]: j for j in spec["joints"]}
    sites = {}
    for m in spec["muscles"]:
        for k, point in enumerate(m["path"]):
            sites.setdefault(point["body"], []).append((f"{m['name']}_{k}", point["point"]))

    def site_xml(body):
        return "".join(f'<site name="{n}" pos="{p[0]!r} {p[1]!r} 0"/>'
                       for n, p in sites.get(body, []))

    def body_xml(name):
        joint = parents[name]
        spec_body = next(b for b in spec["bodies"] if b["name"] == name)
        length, mass = spec_body["length_m"], spec_body["mass_kg"]
        inertia = spec_body.get("inertia_kg_m2", mass * length * length / 12.0)
        com = spec_body.get("com", [0.5 * length, 0.0])
        pos = [joint["parent_anchor"][0] - joint.get("child_anchor", [0, 0])[0],
               joint["parent_anchor"][1] - joint.get("child_anchor", [0, 0])[1]]
        anchor = joint.get("child_anchor", [0.0, 0.0])
        lo, hi = joint["limits_rad"]
        children = "".join(body_xml(c) for c, j in parents.items() if j["parent"] == name)
        return (f'<body name="{name}" pos="{pos[0]!r} {pos[1]!r} 0">'
                f'<joint name="{joint["name"]}" type="hinge" axis="0 0 1" '
                f'pos="{anchor[0]!r} {anchor[1]!r} 0" range="{lo!r} {hi!r}" limited="true"/>'
                f'<inertial pos="{com[0]!r} {com[1]!r} 0" mass="{mass!r}" '
                f'diaginertia="{inertia!r} {inertia!r} {inertia!r}"/>'
                f'{site_xml(name)}{children}</body>')

    roots = "".join(body_xml(c) for c, j in parents.items() if j["parent"] == "ground")
    tendons = "".join(
        f'<spatial name="{m["name"]}">'
        + "".join(f'<site site="{m["name"]}_{k}"/>' for k in range(len(m["path"])))
        + "</spatial>" for m in spec["muscles"])
    actuators = ""
    for m in spec["muscles"]:
        p = dict(DEFAULTS, **{k: m[k] for k in DEFAULTS if k in m})
        lr = lengthranges[m["name"]]
        actuators += (
            f'<muscle name="{m["name"]}" tendon="{m["name"]}" force="{p["force"]!r}" '
            f'scale="{p["scale"]!r}" range="{p["range"][0]!r} {p["range"][1]!r}" '
            f'lmin="{p["lmin"]!r}" lmax="{p["lmax"]!r}" vmax="{p["vmax"]!r}" '
            f'fpmax="{p["fpmax"]!r}" fvmax="{p["fvmax"]!r}" lengthrange="{lr[0]!r} {lr[1]!r}"/>')
    g = gravity or [0.0, 0.0]
    return (f'<mujoco><compiler angle="radian"/>'
            f'<option gravity="{g[0]!r} {g[1]!r} 0"/>'
            f'<worldbody>{site_xml("ground")}{roots}</worldbody>'
            f'<tendon>{tendons}</tendon><actuator>{actuators}</actuator></mujoco>')


def path_lengths(model, data, spec):
    return {m["name"]: data.ten_length[model.tendon(m["name"]).id] for m in spec["muscles"]}


def length_range(model, spec, name, samples=20001):
    """The tendon's shortest and longest length over the box of the joint limits (dense grid)."""
    data = mujoco.MjData(model)
    ranges = [j["limits_rad"] for j in spec["joints"]]
    if len(ranges) == 1:
        grid = [[q] for q in np.linspace(*ranges[0], samples)]
    else:
        axes = [np.linspace(lo, hi, 801) for lo, hi in ranges]
        grid = [list(q) for q in np.array(np.meshgrid(*axes)).reshape(len(axes), -1).T]
    lengths = []
    for q in grid:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_tendon(model, data)
        lengths.append(data.ten_length[model.tendon(name).id])
    return [float(min(lengths)), float(max(lengths))]


def torques(model, data, q, activations):
    data.qpos[:] = q
    data.qvel[:] = 0.0
    data.act[:] = activations
    data.ctrl[:] = activations
    mujoco.mj_forward(model, data)
    return data.qfrc_actuator - data.qfrc_bias + data.qfrc_passive


def jacobian_of(model, data, q, activations, h=1e-7):
    jacobian = np.zeros((len(q), len(q)))
    for j in range(len(q)):
        dq = np.zeros(len(q))
        dq[j] = h
        jacobian[:, j] = (torques(model, data, q + dq, activations)
                          - torques(model, data, q - dq, activations)) / (2 * h)
    return jacobian


def rest(model, activations, start):
    """Newton's method on the torques from `start`, each step at most 0.1 rad."""
    data = mujoco.MjData(model)
    q = np.array(start, dtype=float)
    for _ in range(200):
        tau = torques(model, data, q, activations)
        if np.max(np.abs(tau)) < 1e-14:
            break
        step = -np.linalg.solve(jacobian_of(model, data, q, activations), tau)
        q = q + step * min(1.0, 0.1 / np.max(np.abs(step)))
    jacobian = jacobian_of(model, data, q, activations)
    tau = torques(model, data, q, activations)
    # A rest inside the joint limits and stable (the torque Jacobian negative definite).
    inside = all(lo < a < hi for a, (lo, hi) in zip(q, model.jnt_range))
    stable = bool(np.all(np.linalg.eigvals(0.5 * (jacobian + jacobian.T)) < 0))
    tensions = (-data.actuator_force).tolist()
    residual = float(np.max(np.abs(tau)))
    return q.tolist(), residual, tensions, inside and stable and residual < 1e-12


def rests():
    cases = {
        "examples/models/one_dof_mujoco.toml": [[0.5, 0.3], [0.2, 0.2], [0.9, 0.6], [0.3, 0.7],
                                                [1.0, 1.0], [0.6, 0.9]],
        "examples/models/two_dof_mujoco.toml": [[0.5, 0.3, 0.4, 0.3], [0.2, 0.2, 0.2, 0.2],
                                                [0.9, 0.6, 0.3, 0.5], [0.4, 0.8, 0.6, 0.5],
                                                [1.0, 1.0, 1.0, 1.0], [0.7, 0.9, 0.8, 0.6],
                                                [0.9, 0.3, 0.6, 0.3], [1.0, 0.5, 0.9, 0.4],
                                                [0.8, 0.2, 0.5, 0.5]],
    }
    out = []
    for path, activation_sets in cases.items():
        with open(path, "rb") as f:
            spec = tomllib.load(f)
        for gravity in [None, [0.0, -9.81]]:
            # The length range from the joint limits, by MuJoCo's own tendon lengths.
            probe = mujoco.MjModel.from_xml_string(
                mjcf(spec, {m["name"]: [0.1, 1.0] for m in spec["muscles"]}, gravity))
            ranges = {m["name"]: length_range(probe, spec, m["name"]) for m in spec["muscles"]}
            model = mujoco.MjModel.from_xml_string(mjcf(spec, ranges, gravity))
            for activations in activation_sets:
                angles, residual, tensions, found = rest(
                    model, activations, [0.0] * len(spec["joints"]))
                if not found:
                    continue
                out.append(dict(model=path, gravity=gravity, activations=activations,
                                lengthrange=ranges, angles=angles, residual_nm=residual,
                                tensions_n=tensions))
    return out


def main():
    rng = random.Random(20261222)
    reference = dict(
        mujoco_version=mujoco.__version__,
        script="scripts/mujoco_reference.py",
        curves=curves(rng),
        dynamics=dynamics(rng),
        rests=rests(),
    )
    with open("tests/data/mujoco_reference.json", "w") as f:
        json.dump(reference, f, separators=(",", ":"))
        f.write("\n")


if __name__ == "__main__":
    main()
