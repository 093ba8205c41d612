"""Random arms as MJCF strings: fixed-base serial chains of hinge joints that ExoArm-v0 accepts (test helper)."""

from __future__ import annotations

import numpy as np

AXES = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}


def random_arm_xml(rng: np.random.Generator, n: int, payload: bool = True) -> str:
    """A chain of ``n`` hinges: each joint about a random one of its body's x/y/z axes, links of random length
    (0.05–0.35 m along a random direction), mass (0.2–3 kg) and inertia (a rotated diagonal obeying the triangle
    inequality), armature, a gear-1 torque motor per joint with a random symmetric ctrlrange, limited joint
    ranges, a ``handle`` site on the last link, and (``payload``) the human_upper_arm / human_forearm /
    human_hand payload bodies as jointless children of three links in proximal-to-distal order."""
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")

    def vec(scale: float) -> str:
        return " ".join(f"{x:.6f}" for x in rng.normal(scale=scale, size=3))

    def inertial() -> str:
        d = np.sort(rng.uniform(0.002, 0.05, size=3))
        d[2] = min(d[2], d[0] + d[1] - 1e-4)
        Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        inertia = Q @ np.diag(d) @ Q.T
        full = " ".join(f"{inertia[i, j]:.8f}" for i, j in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)))
        return f'<inertial pos="{vec(0.08)}" mass="{rng.uniform(0.2, 3.0):.4f}" fullinertia="{full}"/>'

    segments = ("human_upper_arm", "human_forearm", "human_hand")
    holders = sorted(rng.choice(n, size=3, replace=n < 3)) if payload else []
    body = f'<site name="handle" pos="{vec(0.05)}" size="0.01"/>'
    for i in reversed(range(n)):
        children = "".join(
            f'<body name="{segments[k]}" pos="{vec(0.02)}" euler="{vec(0.5)}">{inertial()}</body>'
            for k, h in enumerate(holders)
            if h == i
        )
        length = rng.uniform(0.05, 0.35)
        direction = rng.normal(size=3)
        pos = " ".join(f"{x:.6f}" for x in length * direction / np.linalg.norm(direction)) if i else "0 0 0.5"
        lo, hi = -rng.uniform(20, 170), rng.uniform(20, 170)
        body = (
            f'<body name="link{i}" pos="{pos}" euler="{vec(0.6)}">'
            f'<joint name="j{i}" type="hinge" axis="{AXES[str(rng.choice(list(AXES)))]}" range="{lo:.1f} {hi:.1f}"'
            f' armature="{rng.uniform(0.0, 0.05):.4f}" damping="{rng.uniform(0.0, 0.3):.3f}"/>'
            f"{inertial()}{children}{body}</body>"
        )
    motors = "".join(
        f'<motor name="m{i}" joint="j{i}" gear="1" ctrlrange="-{lim:.1f} {lim:.1f}"/>'
        for i, lim in enumerate(rng.uniform(2.0, 80.0, size=n))
    )
    return (
        '<mujoco model="random_arm"><compiler angle="degree" autolimits="true"/>'
        '<option timestep="0.001" gravity="0 0 -9.81" integrator="Euler"/>'
        f"<worldbody>{body}</worldbody><actuator>{motors}</actuator></mujoco>"
    )
