"""Python nodes in a graph (issue 13, must-show 4): cached on the second run (the function is
not called again — calls are counted), an exception fails that node only and is a NodeError
naming it with the Python traceback while the independent branch finishes, bad params are a
GraphError located at line:column in the graph file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import specgraph
from conftest import HERE, project

CALLS = {"gain": 0, "boom": 0}


@specgraph.node(
    type="py_gain",
    version=1,
    inputs={"spd": "Illuminant"},
    outputs={"out": "Illuminant"},
    params={"gain": 1.0},
)
def py_gain(spd, gain):
    """Scales a spectrum."""
    CALLS["gain"] += 1
    return spd * gain


@specgraph.node(type="py_boom", inputs={"spd": "Illuminant"}, outputs={"out": "Illuminant"})
def py_boom(spd):
    CALLS["boom"] += 1
    raise ValueError("the lamp is broken")


def test_a_python_node_runs_and_is_cached_on_the_second_run(tmp_path):
    g = specgraph.load(project(tmp_path, "pynodes.ron"))
    CALLS.update(gain=0, boom=0)
    with pytest.raises(specgraph.NodeError):
        g.run()
    # `gain` and the second `py_gain` (after_boom, skipped) — only `gain` ran.
    assert CALLS == {"gain": 1, "boom": 1}
    r = g.run(targets=["gain"])
    assert CALLS["gain"] == 1, "a cached Python node must not be called again"
    assert r.status("gain") == "cached" and r.status("light") == "cached"
    light, out = r["light"], r["gain"]
    assert isinstance(out, specgraph.Spectrum)
    # The node doubles the engine's D65: compare with numpy on the engine's own values.
    np.testing.assert_array_equal(np.asarray(out), 2.0 * np.asarray(light))
    np.testing.assert_array_equal(out.wavelengths, light.wavelengths)
    # A new param value is a new cache key: called once more.
    g.set("gain.gain", 3.0)
    r = g.run(targets=["gain"])
    assert CALLS["gain"] == 2 and r.status("gain") == "computed"
    np.testing.assert_allclose(np.asarray(r["gain"]), 3.0 * np.asarray(light))


def test_an_exception_fails_only_that_node_with_its_traceback(tmp_path):
    g = specgraph.load(project(tmp_path, "pynodes.ron"))
    with pytest.raises(specgraph.NodeError) as info:
        g.run()
    e = info.value
    assert e.node == "boom"
    message = e.failures["boom"]
    assert "Traceback (most recent call last)" in message
    assert "ValueError: the lamp is broken" in message
    assert "test_nodes.py" in message and "py_boom" in message
    assert "boom" in str(e)
    assert "after_boom" in e.failures, "the dependent of the failed node is skipped"
    assert e.result.status("after_boom") == "skipped"
    # The independent branch finished and its value is there.
    assert e.result.status("gain") in ("computed", "cached")
    assert e.result["gain"].shape == (81,)


def _graph_with(tmp_path: Path, params: str) -> Path:
    text = (HERE / "graphs" / "pynodes.ron").read_text().replace("params: (gain: 2.0)", f"params: {params}")
    p = tmp_path / "graphs" / "bad.ron"
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(text)
    return p


def _line_col(text: str, needle: str):
    i = text.index(needle)
    line = text.count("\n", 0, i) + 1
    col = i - (text.rfind("\n", 0, i) + 1) + 1
    return line, col


@pytest.mark.parametrize(
    "params, needle",
    [
        ("(gian: 2.0)", "gian"),  # unknown param
        ('(gain: "loud")', '"loud"'),  # wrong type
    ],
)
def test_bad_params_are_a_graph_error_at_line_and_column(tmp_path, params, needle):
    path = _graph_with(tmp_path, params)
    with pytest.raises(specgraph.GraphError) as info:
        specgraph.load(path)
    (p,) = info.value.problems
    assert p.code == "bad-param" and p.node == "gain"
    assert (p.line, p.column) == _line_col(path.read_text(), needle)
    assert f"{path}:{p.line}:{p.column}: error[bad-param]" in str(info.value)


def test_a_class_node_gets_its_params_in_its_constructor(tmp_path):
    @specgraph.node(type="py_offset", inputs={"spd": "Illuminant"}, outputs={"out": "Illuminant"}, params={"offset": 0.0})
    class Offset:
        def __init__(self, offset):
            if offset < 0:
                raise ValueError("offset must be ≥ 0")
            self.offset = offset

        def __call__(self, spd):
            return spd + self.offset

    text = (HERE / "graphs" / "pynodes.ron").read_text().replace('type: "py_boom"', 'type: "py_offset", params: (offset: 0.5)')
    p = tmp_path / "graphs" / "offset.ron"
    p.parent.mkdir(parents=True)
    p.write_text(text)
    r = specgraph.load(p).run()
    np.testing.assert_allclose(np.asarray(r["boom"]), np.asarray(r["light"]) + 0.5)
    with pytest.raises(specgraph.GraphError, match="offset must be"):
        specgraph.load(p).set("boom.offset", -1.0)


def test_the_catalogue_lists_python_and_builtin_nodes():
    cat = {n["type"]: n for n in specgraph.nodes()}
    gain = cat["py_gain"]
    assert gain["origin"] == "python" and gain["version"] == 1
    assert gain["params"] == "(gain:1.0)"
    assert gain["inputs"] == [{"name": "spd", "type": "Illuminant", "required": True, "doc": ""}]
    assert gain["doc"] == "Scales a spectrum."
    trace = cat["nband_trace"]
    assert trace["origin"] == "builtin"
    assert {p["name"] for p in trace["inputs"]} >= {"env", "materials"}


def test_an_unknown_node_type_is_located_with_a_suggestion(tmp_path):
    p = tmp_path / "typo.ron"
    text = '(nodes: [\n  (id: "light", type: "illuminnant", params: (spec: "D65")),\n])\n'
    p.write_text(text)
    with pytest.raises(specgraph.GraphError) as info:
        specgraph.load(p)
    (prob,) = info.value.problems
    assert prob.code == "unknown-type"
    assert (prob.line, prob.column) == _line_col(text, '"illuminnant"')
    # The CLI's help, word for word: the suggestion, then where a plugin's node type comes from.
    assert prob.help.startswith("did you mean `illuminant`? (a plugin's node type needs its library")
