"""The 3D replay opens in a real browser and shows the named objects."""

from drake_ivc.report.replay import write_replay
from drake_ivc.scenario import load_scenario
from drake_ivc.simulation import simulate

from .browser import errors, open_page

SCENE_TREE = """() => {
  const names = [];
  window.viewer.scene_tree.object.traverse((o) => names.push(o.name));
  return names;
}"""


def test_replay_html_loads_without_errors_and_names_its_objects(tmp_path):
    result = simulate(
        load_scenario(
            "two_dof_upright",
            [
                "duration_s=0.5",
                "pushes=[{time_s: 0.1, impulse_Ns: [1.0, 0, 0], body: pendulum,"
                " p_BoBq_B: [0, 0, 0.4]}]",
            ],
        )
    )
    path = tmp_path / "replay.html"
    expected = write_replay(result, path)
    with open_page(path.as_uri()) as (page, messages, failed):
        names = page.evaluate(SCENE_TREE)
    assert not errors(messages), errors(messages)
    assert not failed
    for name in ("ground", "sole", "robot", "pendulum", "mass0", "rod0", "zmp", "push"):
        assert name in names, name
    assert "robot/pendulum" in expected


G1_MESH_COUNT = """() => {
  let meshes = 0, knee = false;
  window.viewer.scene_tree.object.traverse((o) => {
    if (o.isMesh && o.geometry && o.geometry.attributes.position.count > 100) meshes += 1;
    if (o.name.includes("left_knee_link")) knee = true;
  });
  return [meshes, knee];
}"""


def test_g1_replay_draws_its_published_meshes(tmp_path):
    result = simulate(load_scenario("g1_push_forward", ["duration_s=1.2"]))
    path = tmp_path / "replay.html"
    expected = write_replay(result, path)
    with open_page(path.as_uri(), settle_ms=3000) as (page, messages, failed):
        meshes, knee = page.evaluate(G1_MESH_COUNT)
        names = page.evaluate(SCENE_TREE)
    assert not errors(messages), errors(messages)
    assert not failed
    assert "robot" in expected and knee
    # G1's links as the URDF's meshes (thousands of vertices each), not shapes.
    assert meshes >= 30, meshes
    for name in ("ground", "sole", "zmp", "push"):
        assert name in names, name
