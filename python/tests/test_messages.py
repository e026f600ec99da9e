"""Errors raised in Python name Python parameters (tol, theta, kernel), never the C++ options
behind them (SpectrumOptions::tolerance, View::theta); numbers are printed as given; the
docstrings cite only pages that ship with the package."""
import inspect
import os
import re

import numpy as np
import pytest

import fwvr


def message(f):
    with pytest.raises(fwvr.Error) as e:
        f()
    return str(e.value)


def test_messages_name_python_parameters(shepp32):
    arr = fwvr.Volume(np.array(shepp32.array))
    m = message(lambda: fwvr.Renderer(arr, tol=1e-8))
    assert m.startswith("tol 1e-08 cannot be met"), m  # no "array: " prefix
    assert message(lambda: fwvr.Renderer(shepp32, tol=1e-8)).startswith("phantom:shepp-logan:32: tol 1e-08")
    assert message(lambda: fwvr.Renderer(shepp32, tol=0)) == "tol=0.0: must be > 0 and < 1"
    assert message(lambda: fwvr.Renderer(shepp32, pad=5)) == "pad=5.0: must be between 0 and 4"
    assert message(lambda: fwvr.Renderer(shepp32, expected_views=0.5)) == "expected_views=0.5: must be >= 1"
    assert message(lambda: fwvr.Renderer(shepp32, kernel="foo")).startswith("kernel 'foo': unknown kernel")
    assert message(lambda: fwvr.Renderer(shepp32, precision="int8")).startswith("precision 'int8'")
    assert message(lambda: fwvr.Renderer(shepp32, taper=100)).startswith("taper 100")
    assert message(lambda: fwvr.Renderer(shepp32, fft="x")).startswith("fft 'x'")
    r = fwvr.Renderer(shepp32)
    m = message(lambda: r.render(180.0000001, 0))
    assert m == "render: theta=180.0000001 is outside [0, 180] degrees", m
    assert message(lambda: r.render(-1e-3, 0)) == "render: theta=-0.001 is outside [0, 180] degrees"
    assert r.render(180.0, 0).shape  # the bound itself is inside
    assert message(lambda: r.render(0, float("nan"))) == "render: phi=nan is not a finite angle"
    assert message(lambda: r.render(0, 0, pixel=-1)) == "pixel=-1: must be a positive finite number"
    k = fwvr.Renderer(shepp32, known_views=[(30, 40)])
    assert "known_views at known_size/known_pixel" in message(lambda: k.render(31, 40))


def test_no_message_names_a_cpp_option(shepp32, tmp_path):
    r = fwvr.Renderer(shepp32)
    raw = tmp_path / "v.raw"
    raw.write_bytes(b"\0" * 8)
    calls = [
        lambda: fwvr.Renderer(shepp32, tol=1e-8),
        lambda: fwvr.Renderer(shepp32, kernel="x"),
        lambda: fwvr.Renderer(shepp32, precision="x"),
        lambda: fwvr.Renderer(shepp32, taper=-1),
        lambda: fwvr.Renderer(shepp32, known_views=[(30, 40)]).render(0, 0),
        lambda: fwvr.Progressive(shepp32, levels=20),
        lambda: r.render(200, 0),
        lambda: r.render(0, 0, size=(0, 4)),
        lambda: r.render_many(rotations=np.ones((2, 3, 3))),
        lambda: fwvr.load(str(raw)),
        lambda: fwvr.load(str(raw), dims=(2, 2, 3), dtype="uint8"),
    ]
    for call in calls:
        m = message(call)
        assert "::" not in m, m
        assert not re.search(r"\d\.\d{6}\b", m) or "1e" in m, m  # no %f-style 180.000000


def test_docstrings_cite_only_pages_that_ship():
    package = os.path.dirname(os.path.abspath(fwvr.__file__))
    texts = [fwvr.__doc__ or ""]
    for name in fwvr.__all__:
        obj = getattr(fwvr, name)
        texts.append(inspect.getdoc(obj) or "")
        for _, member in inspect.getmembers(obj):
            texts.append(getattr(member, "__doc__", None) or "")
    text = "\n".join(t for t in texts if isinstance(t, str))
    assert "DESIGN.md" not in text
    cited = set(re.findall(r"docs/[\w-]+\.md", text))
    assert cited, "the docstrings cite the docs"
    for page in cited:
        assert os.path.isfile(os.path.join(package, page)), page
