"""Compare the frames of two ``preset_frames.sh`` folders: bitwise files, else bitwise pixels (every layer).

A frame whose file differs only in its header (the ``scene_hash`` metadata: the scene's settings text can
change while the image does not) is reported as such; a pixel difference fails. Usage:
``python scripts/compare_frames.py A B``; exit 1 if any frame's pixels differ or a frame is missing.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from scene.exr import read_exr, read_exr_metadata  # noqa: E402


def main(a: Path, b: Path) -> int:
    same = header = bad = 0
    for f in sorted(a.glob("*.exr")):
        g = b / f.name
        if not g.exists():
            print(f"missing: {f.name}")
            bad += 1
        elif f.read_bytes() == g.read_bytes():
            same += 1
        else:
            (xi, xl), (yi, yl) = read_exr(f), read_exr(g)
            xs, ys = {"": xi, **xl}, {"": yi, **yl}
            if xs.keys() == ys.keys() and all(np.array_equal(xs[k], ys[k]) for k in xs):
                header += 1
                ma, mb = read_exr_metadata(f), read_exr_metadata(g)
                diff = sorted(k for k in set(ma) | set(mb) if ma.get(k) != mb.get(k))
                print(f"same pixels, header differs ({', '.join(diff) or 'layout'}): {f.name}")
            else:
                bad += 1
                print(f"PIXELS DIFFER: {f.name}")
    print(f"{same + header + bad} frames: {same} bitwise identical files, {header} identical pixels with another "
          f"header, {bad} differ or missing")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]), Path(sys.argv[2])))
