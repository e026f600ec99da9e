"""Images from Python equal the CLI's .npy for the same views: the same library, the same plan
(tolerance, kernel, padding), the same FFT. The bound 1e-6 of the peak allows nothing but
float32 rounding; measured: bit for bit equal (max difference 0)."""
import subprocess

import numpy as np

import fwvr

VIEWS = [(0.0, 0.0), (37.0, 123.0), (90.0, 90.0), (151.5, 300.0)]


def test_render_equals_cli_single_view(cli, shepp32, tmp_path):
    r = fwvr.Renderer(shepp32)
    for theta, phi in VIEWS[:2]:
        out = tmp_path / f"v_{theta}_{phi}.npy"
        subprocess.run([cli, "render", "phantom:shepp-logan:32", "--theta", str(theta), "--phi", str(phi),
                        "-o", str(out)], check=True, capture_output=True)
        ref = np.load(out)
        img = r.render(theta, phi)
        assert img.dtype == np.float32 and img.shape == ref.shape
        assert np.max(np.abs(img - ref)) <= 1e-6 * np.max(np.abs(ref))


def test_render_many_equals_cli_views_file(cli, tmp_path):
    views_file = tmp_path / "views.txt"
    views_file.write_text("".join(f"{t} {p}\n" for t, p in VIEWS))
    outdir = tmp_path / "out"
    subprocess.run([cli, "render", "phantom:shepp-logan:32", "--views", str(views_file), "--size", "40x24",
                    "--pixel", "1.25", "-o", str(outdir) + "/"], check=True, capture_output=True)
    # The CLI plans for the number of views in the file; views= gives the planner the same hint.
    r = fwvr.Renderer(fwvr.load("phantom:shepp-logan:32"), expected_views=len(VIEWS))
    batch = r.render_many(VIEWS, size=(40, 24), pixel=1.25)
    assert batch.shape == (len(VIEWS), 24, 40)
    for i in range(len(VIEWS)):
        ref = np.load(outdir / f"view_{i:04d}.npy")
        assert np.max(np.abs(batch[i] - ref)) <= 1e-6 * np.max(np.abs(ref))


def test_python_m_fwvr_is_the_cli(tmp_path):
    import sys
    res = subprocess.run([sys.executable, "-m", "fwvr", "render", "phantom:shepp-logan:8", "--theta", "200",
                          "--phi", "0", "-o", str(tmp_path / "x.npy")], capture_output=True, text=True)
    assert res.returncode == 2, res  # docs/contract.md: bad usage
    assert "theta" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x.npy").exists()
