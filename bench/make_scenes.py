#!/usr/bin/env python3
"""Writes the rt-bench scenes into tests/data/bench/ (course text format).

Deterministic: a fixed-seed LCG, so rerunning reproduces the committed files
byte for byte. practice2 is not generated: rt-bench reads the official
tests/data/course/practice2.txt. Nor are the mesh scenes: mesh-dragon-10k is
the course's tests/data/course/practice5_dragon_10k.txt, mesh-100k and mesh-1m
are built in memory by bench/mesh_scenes.cpp (a 1M-triangle scene would be
~150 MB of text), mesh-engine is Debian's assimp-testmodels 2CylinderEngine.glb.
"""
import math
import pathlib

OUT = pathlib.Path(__file__).resolve().parent.parent / "tests" / "data" / "bench"


class Lcg:
    """Numerical Recipes' 32-bit LCG: the same numbers on every Python."""

    def __init__(self, seed):
        self.state = seed & 0xFFFFFFFF

    def uniform(self, lo=0.0, hi=1.0):
        self.state = (1664525 * self.state + 1013904223) & 0xFFFFFFFF
        return lo + (hi - lo) * (self.state / 2**32)


def fmt(*values):
    return " ".join(f"{v:.6g}" for v in values)


def header(lines, width, height, depth, camera, look_at, fov_x, bg, ambient):
    fwd = [look_at[i] - camera[i] for i in range(3)]
    n = math.sqrt(sum(c * c for c in fwd))
    fwd = [c / n for c in fwd]
    right = [-fwd[2], 0.0, fwd[0]]  # forward x (0, 1, 0)
    n = math.sqrt(sum(c * c for c in right))
    right = [c / n for c in right]
    up = [right[1] * fwd[2] - right[2] * fwd[1], right[2] * fwd[0] - right[0] * fwd[2],
          right[0] * fwd[1] - right[1] * fwd[0]]
    lines += [f"DIMENSIONS {width} {height}", f"RAY_DEPTH {depth}", f"BG_COLOR {fmt(*bg)}",
              f"AMBIENT_LIGHT {fmt(*ambient)}", f"CAMERA_POSITION {fmt(*camera)}",
              f"CAMERA_RIGHT {fmt(*right)}", f"CAMERA_UP {fmt(*up)}", f"CAMERA_FORWARD {fmt(*fwd)}",
              f"CAMERA_FOV_X {fmt(fov_x)}"]


def directional(lines, direction, intensity):
    lines += ["NEW_LIGHT", f"LIGHT_DIRECTION {fmt(*direction)}", f"LIGHT_INTENSITY {fmt(*intensity)}"]


def point(lines, position, intensity, attenuation):
    lines += ["NEW_LIGHT", f"LIGHT_POSITION {fmt(*position)}", f"LIGHT_ATTENUATION {fmt(*attenuation)}",
              f"LIGHT_INTENSITY {fmt(*intensity)}"]


def primitive(lines, shape, size, position=None, rotation=None, color=(1, 1, 1), material=None, ior=None):
    lines += ["NEW_PRIMITIVE", f"{shape} {fmt(*size)}"]
    if position is not None:
        lines.append(f"POSITION {fmt(*position)}")
    if rotation is not None:
        lines.append(f"ROTATION {fmt(*rotation)}")
    lines.append(f"COLOR {fmt(*color)}")
    if material is not None:
        lines.append(material)
    if ior is not None:
        lines.append(f"IOR {fmt(ior)}")


def random_rotation(rng):
    q = [rng.uniform(-1, 1) for _ in range(4)]
    n = math.sqrt(sum(c * c for c in q)) or 1.0
    return [c / n for c in q]


def anchor():
    """Two planes, a glass and a mirror sphere, a rotated box, an ellipsoid;
    one directional and two attenuated point lights; depth 6; 800x600."""
    lines = []
    header(lines, 800, 600, 6, camera=(0, 2.2, 4.5), look_at=(0, 1, -2), fov_x=1.2,
           bg=(0.45, 0.6, 0.9), ambient=(0.04, 0.04, 0.05))
    directional(lines, (0.4, 0.8, 0.45), (0.9, 0.85, 0.8))
    point(lines, (-2.5, 3.0, 0.5), (1.5, 1.2, 0.8), (1, 0, 0.08))
    point(lines, (2.5, 2.0, -1.0), (0.6, 0.9, 1.6), (1, 0.1, 0.05))
    primitive(lines, "PLANE", (0, 1, 0), color=(0.6, 0.6, 0.55))
    primitive(lines, "PLANE", (0, 0, 1), position=(0, 0, -7), color=(0.5, 0.55, 0.6))
    primitive(lines, "ELLIPSOID", (1, 1, 1), position=(-1.4, 1, -2), color=(1, 1, 1),
              material="DIELECTRIC", ior=1.5)
    primitive(lines, "ELLIPSOID", (0.9, 0.9, 0.9), position=(1.5, 0.9, -3), color=(0.9, 0.9, 0.95),
              material="METALLIC")
    primitive(lines, "BOX", (0.6, 0.6, 0.6), position=(0.2, 0.6, -0.6),
              rotation=(0.0, 0.3826834, 0.0, 0.9238795), color=(0.9, 0.3, 0.2))
    primitive(lines, "ELLIPSOID", (0.4, 0.7, 0.4), position=(-0.2, 0.7, -4.2),
              rotation=(0.2, 0.0, 0.1, 0.97), color=(0.2, 0.8, 0.3))
    return lines


def stress(count, seed):
    """`count` ellipsoids and boxes of mixed materials on a cubic grid that
    fills the same 10x10x10 volume whatever the count, 800x600."""
    rng = Lcg(seed)
    side = math.ceil(count ** (1 / 3) - 1e-9)
    spacing = 10.0 / side
    lines = []
    header(lines, 800, 600, 5, camera=(13, 10, 16), look_at=(0, -0.5, 0), fov_x=1.0,
           bg=(0.3, 0.35, 0.5), ambient=(0.05, 0.05, 0.05))
    directional(lines, (0.3, 0.9, 0.3), (0.9, 0.9, 0.85))
    point(lines, (0, 9, 0), (3, 2.5, 2), (1, 0, 0.02))
    primitive(lines, "PLANE", (0, 1, 0), position=(0, -5.5, 0), color=(0.5, 0.5, 0.5))
    placed = 0
    for ix in range(side):
        for iy in range(side):
            for iz in range(side):
                if placed == count:
                    break
                placed += 1
                center = [(i + 0.5) * spacing - 5.0 for i in (ix, iy, iz)]
                center = [c + rng.uniform(-0.1, 0.1) * spacing for c in center]
                size = [rng.uniform(0.15, 0.4) * spacing for _ in range(3)]
                color = [rng.uniform(0.2, 1.0) for _ in range(3)]
                m = rng.uniform()
                material, ior = (None, None)
                if m > 0.9:
                    material, ior = "DIELECTRIC", rng.uniform(1.2, 1.6)
                elif m > 0.7:
                    material = "METALLIC"
                shape = "BOX" if rng.uniform() < 0.5 else "ELLIPSOID"
                primitive(lines, shape, size, position=center, rotation=random_rotation(rng), color=color,
                          material=material, ior=ior)
    return lines


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    for name, lines in (("anchor", anchor()), ("stress-1k", stress(1000, 1)), ("stress-10k", stress(10000, 2))):
        (OUT / f"{name}.txt").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
