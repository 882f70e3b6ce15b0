"""scenarios/mecanum6/mecanum6.urdf is exactly what its generator script writes (so they cannot drift)."""

import subprocess
import sys

from tipqp.paths import repo_root


def test_make_urdf_reproduces_the_committed_urdf(tmp_path):
    folder = repo_root() / "scenarios" / "mecanum6"
    out = tmp_path / "mecanum6.urdf"
    subprocess.run([sys.executable, str(folder / "make_urdf.py"), str(out)], check=True, capture_output=True)
    assert out.read_bytes() == (folder / "mecanum6.urdf").read_bytes(), (
        "scenarios/mecanum6/mecanum6.urdf is stale: rerun make_urdf.py"
    )
