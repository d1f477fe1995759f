"""Data-set helpers at their edges: the summary's object limit, a batch of one planned grasp, output
folders (another run's, a file, one without a data set), URDF links, planned and sampled rows, the
``also`` subsample over chunks, a task's summary and file, and the table's columns (the engine:
test_dataset_engine.py)."""

import json
import os
import time

import numpy as np
import pytest

pytest.importorskip("pyarrow")

import ellipgrasp.dataset.labelling as labelling  # noqa: E402
from ellipgrasp import Grasp, evaluate  # noqa: E402
from ellipgrasp.dataset.labelling import Task, _also_values, _stacked, draw_grasps  # noqa: E402
from ellipgrasp.dataset.options import DatasetOptions  # noqa: E402
from ellipgrasp.dataset.reading import format_summary  # noqa: E402
from ellipgrasp.dataset.resume import prepare_folder  # noqa: E402
from ellipgrasp.dataset.schema import grasp_table  # noqa: E402
from ellipgrasp.dataset.sources import ObjectSource  # noqa: E402
from ellipgrasp.mesh import antipodal_grasps, parallel_jaw_grasps, plan_grasps, resolve_object, surface_grasps  # noqa: E402
from ellipgrasp.mesh.jaw_planning import plan_jaw_grasps  # noqa: E402

STATS = {"rows": 2, "force_closure_share": 0.5, "quality_q10": 0.1, "quality_q50": 0.2, "quality_q90": 0.3}


@pytest.mark.parametrize("count, shown", [(50, 50), (51, 50)])
def test_summary_lists_fifty_objects_by_default(count, shown):
    """The default limit is 50 objects: 50 are all listed, the 51st becomes '... 1 more objects'."""
    result = {"objects": [{"object_id": f"o{k}", "status": "ok", **STATS} for k in range(count)], "overall": STATS}
    lines = format_summary(result).splitlines()
    assert [line.split()[0] for line in lines[2:2 + shown]] == [f"o{k}" for k in range(shown)]
    more = [line.strip() for line in lines if line.startswith("...")]
    assert more == ([] if count == shown else [f"... {count - shown} more objects"])
    assert lines[-1].split()[:3] == ["all", str(count), "objects"] and len(lines) == 3 + shown + len(more)


def test_one_planned_grasp_stacks_as_a_batch_of_one_with_hard_contacts():
    """A single grasp becomes a batch (1,) of the same arrays; hard contacts stay hard."""
    single = Grasp([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]], [[0, 0, -1], [0, 0, 1]], 0.5, 2.0)
    batch = _stacked([single])
    assert batch.batch_shape == (1,)
    np.testing.assert_array_equal(batch.soft, [[False, False]])
    np.testing.assert_array_equal(batch.points[0], single.points)


def test_overwrite_of_a_folder_with_only_a_run_record(tmp_path):
    """A folder holding only another run's run.json (no objects/ folder, no manifest) is refused,
    then cleared by overwrite: the new record is written and objects/ made."""
    out = tmp_path / "set"
    out.mkdir()
    (out / "run.json").write_text('{"schema_version": 1, "sources": [], "options": {}}')
    record = {"schema_version": 3, "sources": ["box"], "options": {"seed": 0}}
    with pytest.raises(ValueError, match=r"other settings \(schema_version 1 \(now 3\)\)"):
        prepare_folder(str(out), record, overwrite=False)
    assert prepare_folder(str(out), record, overwrite=True) is False
    assert sorted(os.listdir(out)) == ["objects", "run.json"] and os.listdir(out / "objects") == []
    assert prepare_folder(str(out), record, overwrite=False) is True


def test_a_record_with_an_option_no_longer_known_is_another_record(tmp_path):
    """A stored record whose settings all match but that has an option the new one lacks: no setting
    of the new record differs, so the message says 'another record'."""
    out = str(tmp_path / "set")
    record = {"schema_version": 3, "sources": ["box"], "options": {"seed": 0}}
    prepare_folder(out, {**record, "options": {"seed": 0, "retired": True}}, overwrite=False)
    with pytest.raises(ValueError, match=r"other settings \(another record\); rerun"):
        prepare_folder(out, record, overwrite=False)


def test_a_link_of_two_parts_is_their_union_named_after_the_file(tmp_path):
    """Two collision boxes of one link (at x = -1 and x = +1, each 1 x 1 x 1) are merged into one
    object of both volumes spanning x in [-1.5, 1.5], named after the URDF file."""
    from ellipgrasp.mesh import load_urdf

    box = "<geometry><box size='1 1 1'/></geometry>"
    (tmp_path / "pair.urdf").write_text(f"<robot><link name='a'><collision><origin xyz='-1 0 0'/>{box}</collision>"
                                        f"<collision><origin xyz='1 0 0'/>{box}</collision></link></robot>")
    obj = load_urdf(tmp_path / "pair.urdf")
    np.testing.assert_allclose(obj.mesh.bounds, [[-1.5, -0.5, -0.5], [1.5, 0.5, 0.5]], atol=1e-12)
    assert obj.mesh.volume == pytest.approx(2.0, rel=1e-12) and obj.name == "pair.urdf"


def test_a_bad_mesh_scale_is_named(tmp_path):
    """A mesh's scale must be one or three finite numbers; the message names the link, the element and
    the attribute."""
    import trimesh

    from ellipgrasp.mesh import load_urdf

    trimesh.creation.box(extents=(1.0, 1.0, 1.0)).export(tmp_path / "m.obj")
    (tmp_path / "s.urdf").write_text("<robot><link name='a'><visual><geometry><mesh filename='m.obj' scale='1 2'/>"
                                     "</geometry></visual></link></robot>")
    with pytest.raises(ValueError, match=r"^link 'a' visual 1 mesh scale must be 3 finite numbers; got '1 2'\.$"):
        load_urdf(tmp_path / "s.urdf")


@pytest.mark.parametrize("rpy, extents", [("1.5707963267948966 0 0", [0.1, 0.3, 0.2]),  # roll about x: y and z swap
                                          ("0 1.5707963267948966 0", [0.3, 0.2, 0.1]),  # pitch about y: x and z
                                          ("1.5707963267948966 1.5707963267948966 0", [0.2, 0.3, 0.1])])
def test_urdf_roll_and_pitch_turn_about_the_fixed_axes(tmp_path, rpy, extents):
    """A 0.1 x 0.2 x 0.3 box turned by roll, then pitch, about the fixed x and y axes (URDF's
    R = Rz(yaw) Ry(pitch) Rx(roll)): its extents are the permuted sides."""
    from ellipgrasp.mesh import load_urdf

    (tmp_path / "r.urdf").write_text(f"<robot><link name='a'><visual><origin rpy='{rpy}'/><geometry>"
                                     "<box size='0.1 0.2 0.3'/></geometry></visual></link></robot>")
    np.testing.assert_allclose(load_urdf(tmp_path / "r.urdf").mesh.extents, extents, atol=1e-12)


@pytest.mark.parametrize("max_width, cone", [(None, None), (0.3, "single")])
def test_planned_parallel_jaw_rows_are_the_jaw_planners_top_grasps(lump, max_width, cone):
    """plan=True with the parallel gripper: the jaw planner's top ``count`` grasps and their widths,
    planned with the options' pads, friction, force, rounds and cone (the paper model by default),
    the task's seed, and an opening of max_width (None: the object's largest extent). An object
    without symmetry: no tied grasps whose order could swap between the two plans."""
    obj = lump
    options = DatasetOptions(gripper="parallel", plan=True, plan_rounds=2, friction=0.6, max_force=4.0, torsion=0.003,
                             max_width=max_width, cone=cone)
    task = Task(ObjectSource("lump", "lump"), 0, 0, 3, 11, "unused.parquet", options)
    grasp, widths, how = draw_grasps(obj, task)
    width = float(np.max(obj.mesh.extents)) if max_width is None else max_width
    expected = plan_jaw_grasps(obj, max_width=width, torsion=0.003, friction=0.6, max_force=4.0, top=3, rounds=2,
                               cone=cone or "paper", check=False, seed=11)
    assert how == "planned" and grasp.batch_shape == (3,) and len(expected.grasps) == 3
    np.testing.assert_array_equal(grasp.points, np.stack([p.grasp.points for p in expected.grasps]))
    np.testing.assert_array_equal(widths, [p.jaw["width"] for p in expected.grasps])
    assert np.all(grasp.torsion == 0.003) and np.all(grasp.friction == 0.6) and np.all(grasp.max_force == 4.0)


@pytest.mark.parametrize("cone", [None, "single"])
def test_planned_fingertip_rows_are_the_planners_top_grasps(lump, cone):
    """plan=True with fingertips: plan_grasps' top ``count`` grasps of ``fingers`` contacts, planned
    with the options' friction, force, rounds and cone (the paper model by default) and the task's
    seed (an object without symmetry, as above)."""
    obj = lump
    options = DatasetOptions(fingers=3, plan=True, plan_rounds=2, friction=0.6, max_force=4.0, cone=cone)
    grasp, widths, how = draw_grasps(obj, Task(ObjectSource("lump", "lump"), 0, 0, 3, 13, "unused.parquet", options))
    expected = plan_grasps(obj, fingers=3, top=3, rounds=2, friction=0.6, max_force=4.0, cone=cone or "paper",
                           check=False, seed=13)
    assert how == "planned" and widths is None and len(expected.grasps) == 3
    np.testing.assert_array_equal(grasp.points, np.stack([p.grasp.points for p in expected.grasps]))
    assert np.all(grasp.friction == 0.6) and np.all(grasp.max_force == 4.0)


def test_a_planner_that_finds_nothing_is_a_whole_message(monkeypatch):
    """plan=True and no grasp found: a ValueError naming the object and the rounds."""
    monkeypatch.setattr(labelling, "plan_grasps", lambda obj, **given: type("Empty", (), {"grasps": []})())
    task = Task(ObjectSource("box", "box"), 0, 0, 3, 13, "unused.parquet", DatasetOptions(plan=True, plan_rounds=2))
    with pytest.raises(ValueError) as raised:
        draw_grasps(resolve_object("box"), task)
    assert str(raised.value) == "the planner found no grasp of box (trimesh.creation) in 2 rounds."


@pytest.mark.parametrize("sampler, other", [("antipodal", surface_grasps), ("surface", antipodal_grasps)])
def test_sampled_fingertip_rows_come_from_the_chosen_sampler(sampler, other):
    """plan=False with fingertips: the named sampler's grasps with the options' friction and force
    bounds and the task's seed (the other sampler gives other points)."""
    obj = resolve_object("box")
    options = DatasetOptions(fingers=3, sampler=sampler, friction=0.6, max_force=4.0, min_force=0.5)
    grasp, widths, how = draw_grasps(obj, Task(ObjectSource("box", "box"), 0, 0, 5, 17, "unused.parquet", options))
    chosen = {"antipodal": antipodal_grasps, "surface": surface_grasps}[sampler]
    assert how == "sampled" and widths is None and grasp.batch_shape == (5,)
    np.testing.assert_array_equal(grasp.points, chosen(obj, 3, 5, 0.6, 4.0, 0.5, 17).points)
    assert not np.array_equal(grasp.points, other(obj, 3, 5, 0.6, 4.0, 0.5, 17).points)
    assert np.all(grasp.min_force == 0.5) and np.all(grasp.max_force == 4.0) and np.all(grasp.friction == 0.6)


def test_sampled_parallel_jaw_rows_carry_the_options_pads_and_min_force():
    """plan=False with the parallel gripper: parallel_jaw_grasps' jaws for the task's seed and the
    options' opening, friction, force and pads, with the options' min_force on every pad."""
    obj = resolve_object("capsule")
    options = DatasetOptions(gripper="parallel", friction=0.6, max_force=4.0, min_force=0.5, torsion=0.003, max_width=0.3)
    grasp, widths, how = draw_grasps(obj, Task(ObjectSource("capsule", "capsule"), 0, 0, 4, 19, "unused.parquet", options))
    jaws = parallel_jaw_grasps(obj, 4, 0.3, friction=0.6, max_force=4.0, torsion=0.003, seed=19)
    assert how == "sampled" and grasp.batch_shape == (4,)
    np.testing.assert_array_equal(grasp.points, jaws.grasp.points)
    np.testing.assert_array_equal(widths, jaws.width)
    assert np.all(grasp.torsion == 0.003) and np.all(grasp.min_force == 0.5) and np.all(grasp.max_force == 4.0)


def _also_rows(grasp, options, first, count):
    """{row: (force closure, quality)} of the ``also`` polyhedral columns of a task of rows first..first+count-1."""
    task = Task(ObjectSource("box", "box"), 0, first, count, 0, "unused.parquet", options)
    out = _also_values(grasp[first:first + count], task)
    if not out:
        return {}
    return {first + k: (fc, q) for k, (fc, q) in enumerate(zip(out["polyhedral_force_closure"], out["polyhedral_quality"]))
            if q is not None}


@pytest.mark.parametrize("share, rows", [(0.25, 3), (0.05, 1)])
def test_also_rows_are_the_same_whatever_the_chunks(share, rows):
    """ceil(share * per_object) rows (at least one) carry the polyhedral values, the same rows whether
    the object is one task or twelve tasks of one row, with the values evaluate gives them."""
    grasp = surface_grasps(resolve_object("box"), 3, 12, 0.5, 5.0, 0.0, 1)
    options = DatasetOptions(per_object=12, also=("polyhedral",), also_share=share, seed=3)
    whole = _also_rows(grasp, options, 0, 12)
    split = {}
    for first in range(12):
        split.update(_also_rows(grasp, options, first, 1))
    assert len(whole) == rows and split == whole
    picked = sorted(whole)
    reference = evaluate(grasp[np.array(picked)], "polyhedral")
    assert [whole[k][1] for k in picked] == reference.quality.tolist()
    assert [whole[k][0] for k in picked] == reference.force_closure.tolist()


def test_planned_also_share_is_of_the_planned_rows():
    """With plan the share is of the rows kept (not of per_object): 1 of 4 rows, at least one."""
    grasp = surface_grasps(resolve_object("box"), 3, 4, 0.5, 5.0, 0.0, 1)
    options = DatasetOptions(per_object=1000, plan=True, also=("polyhedral",), also_share=0.001, seed=3)
    assert len(_also_rows(grasp, options, 0, 4)) == 1


def _open_box(tmp_path):
    """An OBJ file of a 4 x 6 x 8 cm box with its top face left out (not watertight)."""
    import trimesh

    box = trimesh.creation.box((0.04, 0.06, 0.08))
    keep = box.face_normals[:, 2] < 0.9
    path = tmp_path / "open_box.obj"
    trimesh.Trimesh(box.vertices, box.faces[keep], process=False).export(path)
    return str(path)


def test_a_task_writes_its_summary_and_a_zstd_file_with_the_pads_torsion(tmp_path):
    """run_task on a parallel-jaw task of an open box: the summary names the source, lists the
    watertightness warning once, and its seconds lie within the call; the file is zstd-compressed and
    every row carries the options' pad torsion."""
    import pyarrow.parquet as pq

    source = _open_box(tmp_path)
    options = DatasetOptions(gripper="parallel", torsion=0.003, max_width=0.1, per_object=6)
    task = Task(ObjectSource("open_box", source), 0, 0, 6, 5, str(tmp_path / "open_box.parquet"), options)
    before = time.perf_counter()
    summary = labelling.run_task(task)
    elapsed = time.perf_counter() - before
    assert summary["status"] == "ok" and summary["source"] == source and summary["rows"] == 6
    assert summary["warnings"] == ["open_box.obj is not watertight: using the centroid of its convex hull as the "
                                   "reference point."]
    assert 0.0 <= summary["seconds"] <= elapsed
    file = pq.ParquetFile(task.path)
    meta = file.metadata.row_group(0)
    assert {meta.column(k).compression for k in range(meta.num_columns)} == {"ZSTD"}
    table = file.read(columns=["torsion", "contact_type"]).to_pydict()
    assert table["torsion"] == [0.003] * 6 and table["contact_type"] == ["soft"] * 6


def test_a_task_of_an_unreadable_mesh_fails_with_its_source_and_seconds(tmp_path):
    """An unreadable object file: status "failed" with the loader's message, the source and seconds
    within the call; no file written."""
    source = tmp_path / "broken.obj"
    source.write_text("this is not a mesh\n")
    task = Task(ObjectSource("broken", str(source)), 0, 0, 4, 5, str(tmp_path / "broken.parquet"), DatasetOptions())
    before = time.perf_counter()
    summary = labelling.run_task(task)
    elapsed = time.perf_counter() - before
    assert summary["status"] == "failed" and summary["source"] == str(source) and "broken.obj" in summary["error"]
    assert 0.0 <= summary["seconds"] <= elapsed and not os.path.exists(task.path)


@pytest.mark.parametrize("settings, expected", [
    ({}, {}),
    ({"preset": "accurate"}, {"preset": "accurate"}),
    ({"cone": "single", "values": "dmin"}, {"cone": "single", "early_rejection": True}),
])
def test_the_ellipsoid_options_hand_on_preset_cone_and_early_rejection(settings, expected):
    """The options given to evaluate: preset or cone when set, early rejection for values "dmin"."""
    assert DatasetOptions(**settings).ellipsoid_options() == expected


def test_a_table_with_columns_outside_the_schema_is_refused():
    """Columns the schema does not have: a ValueError naming the first of them in sorted order."""
    with pytest.raises(ValueError) as raised:
        grasp_table({"zeta": 1, "quality": np.zeros(2), "alpha": 2}, 2)
    assert str(raised.value) == "column 'alpha' is not in the data set's schema."


def test_out_that_is_a_file_is_refused_with_the_whole_message(tmp_path):
    out = tmp_path / "set"
    out.write_text("x")
    with pytest.raises(ValueError) as raised:
        prepare_folder(str(out), {"sources": []}, overwrite=False)
    assert str(raised.value) == f"out must be a folder for the data set; {str(out)!r} is a file."


@pytest.mark.parametrize("other_files", [[], ["objects/notes.txt"]])
def test_a_folder_without_a_data_set_is_used_as_it_is(tmp_path, other_files):
    """An existing folder holding no data set (nothing, or only files that are not Parquet) is
    taken: a new run (False), its record written, other files left alone."""
    out = tmp_path / "set"
    (out / "objects").mkdir(parents=True)
    for name in other_files:
        (out / name).write_text("x")
    record = {"schema_version": 3, "sources": ["box"], "options": {"seed": 0}}
    assert prepare_folder(str(out), record, overwrite=False) is False
    with open(out / "run.json", encoding="utf-8") as handle:
        assert json.load(handle) == record
    assert sorted(os.listdir(out / "objects")) == [name.split("/")[1] for name in other_files]


@pytest.mark.parametrize("left", ["manifest.json", "objects/a.parquet"])
def test_a_data_set_without_its_run_record_is_refused(tmp_path, left):
    """A manifest or a Parquet file in objects/ is a data set even without run.json: refused, saying
    run.json is missing, unless overwrite (it cannot be told to be of the same settings)."""
    out = tmp_path / "set"
    (out / "objects").mkdir(parents=True)
    (out / left).write_text("x")
    record = {"schema_version": 3, "sources": ["box"], "options": {"seed": 0}}
    with pytest.raises(ValueError) as refused:
        prepare_folder(str(out), record, overwrite=False)
    assert str(refused.value) == (f"out {str(out)!r} holds a data set without its run.json (a manifest or Parquet "
                                  "files), so its settings are unknown and it cannot be resumed; overwrite it "
                                  "(--overwrite).")
    assert prepare_folder(str(out), record, overwrite=True) is False and not os.path.exists(out / left)
