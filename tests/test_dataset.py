"""Grasp data sets: sources, URDF objects, the Parquet schema, the engines (same rows in this
process, on an embedded cluster and on a given scheduler), reading back with pyarrow, pandas,
DuckDB and Dask, summaries, failures and the command line."""

import json
import os
import re
import subprocess
import sys
import time

import numpy as np
import pytest

pytest.importorskip("pyarrow")
pytest.importorskip("distributed")

import pyarrow.parquet as pq  # noqa: E402
import trimesh  # noqa: E402

import ellipgrasp.dataset as ds  # noqa: E402
from ellipgrasp import Grasp, evaluate  # noqa: E402
from ellipgrasp.cli import main  # noqa: E402
from ellipgrasp.mesh import load_object, load_urdf  # noqa: E402

#: The label columns: equal to 1e-9 between runs, not bitwise (the compiled kernels' last bits differ
#: between runs on a few grasps in a thousand: 1e-15, and up to 1e-11 in the iterated exact distance).
LABELS = ("quality", "d1", "d2", "distance", "refined_quality", "exact_quality", "exact_epsilon_lower",
          "sound_quality", "polyhedral_quality")


def _same_rows(a, b):
    """Two tables hold the same rows: every column equal, the label columns to 1e-9 (nulls alike)."""
    assert a.column_names == b.column_names and a.num_rows == b.num_rows
    for name in a.column_names:
        if name in LABELS:
            x, y = (np.array([np.nan if v is None else v for v in t.column(name).to_pylist()], dtype=float)
                    for t in (a, b))
            np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-12, err_msg=name)
        else:
            assert a.column(name).equals(b.column(name)), name


BOX_URDF = """<robot name="r"><link name="body">
  <collision><origin xyz="{xyz}" rpy="{rpy}"/><geometry>{geometry}</geometry></collision>
</link></robot>"""


def _urdf(folder, name, geometry, xyz="0 0 0", rpy="0 0 0"):
    path = folder / name
    path.write_text(BOX_URDF.format(xyz=xyz, rpy=rpy, geometry=geometry))
    return str(path)


def _objects_folder(tmp_path):
    """A folder: two URDF objects using their own meshes, a plain mesh, and one nested deeper."""
    root = tmp_path / "objects"
    (root / "a").mkdir(parents=True)
    (root / "b" / "deep").mkdir(parents=True)
    trimesh.creation.box(extents=(1.0, 2.0, 3.0)).export(root / "a" / "part.obj")
    _urdf(root / "a", "a.urdf", '<mesh filename="part.obj" scale="0.02 0.02 0.02"/>')
    trimesh.creation.icosphere(2, radius=0.03).export(root / "b" / "ball.stl")
    trimesh.creation.cylinder(radius=0.02, height=0.08).export(root / "b" / "deep" / "can.ply")
    (root / "b" / "notes.txt").write_text("not a mesh")
    return root


# ------------------------------------------------------------------ sources


def test_folder_sources_skip_the_meshes_their_urdfs_use(tmp_path):
    root = _objects_folder(tmp_path)
    objects = ds.expand_sources([str(root)])
    assert [o.object_id for o in objects] == ["objects/a/a", "objects/b/ball", "objects/b/deep/can"]
    assert objects[0].path.endswith("a.urdf") and objects[2].partition == "objects__b__deep__can.parquet"


def test_sources_globs_files_built_ins_and_duplicates(tmp_path):
    root = _objects_folder(tmp_path)
    ball = str(root / "b" / "ball.stl")
    objects = ds.expand_sources([ball, str(root / "b" / "**" / "*.ply"), "box", ball, str(root / "b")])
    assert [o.object_id for o in objects] == ["ball", "can", "box"]  # the folder's two files were given already


def test_same_id_from_two_folders_is_made_unique(tmp_path):
    for side in ("x", "y"):
        (tmp_path / side / "set").mkdir(parents=True)
        trimesh.creation.box().export(tmp_path / side / "set" / "m.obj")
    objects = ds.expand_sources([str(tmp_path / "x" / "set"), str(tmp_path / "y" / "set")])
    assert [o.object_id for o in objects] == ["set/m", "set/m~2"]


def test_relative_folders_and_hidden_files_give_data_sets_that_read_back(tmp_path, monkeypatch):
    """Sources "." and ".." are named by their folders (not "./" or "../" ids), and a file whose name
    starts with a dot gets a partition that is not a hidden file: the data set reads back whole."""
    (tmp_path / "set" / "inner").mkdir(parents=True)
    trimesh.creation.box(extents=(0.04, 0.05, 0.06)).export(tmp_path / "set" / "cube.obj")
    trimesh.creation.box(extents=(0.03, 0.05, 0.07)).export(tmp_path / "set" / "inner" / ".brick.obj")
    monkeypatch.chdir(tmp_path / "set" / "inner")
    assert [o.object_id for o in ds.expand_sources([".."])] == ["set/cube", "set/inner/.brick"]
    objects = ds.expand_sources([".", ".brick.obj"])
    assert [o.object_id for o in objects] == ["inner/.brick"]  # the same file once
    assert ds.ObjectSource(".brick", ".brick.obj").partition == "_brick.parquet"
    ds.build_dataset(["..", ".brick.obj"], str(tmp_path / "out"), workers=0, show=False, per_object=3)
    ds.build_dataset([".brick.obj"], str(tmp_path / "hidden"), workers=0, show=False, per_object=3)
    assert ds.read(str(tmp_path / "out")).num_rows == 6 and ds.read(str(tmp_path / "hidden")).num_rows == 3


@pytest.mark.parametrize("make, message", [
    (lambda p: str(p / "missing.obj"), "does not exist"),
    (lambda p: (p / "empty").mkdir() or str(p / "empty"), "folder without mesh or URDF files"),
    (lambda p: (p / "x.txt").write_text("x") and str(p / "x.txt"), "not a mesh or URDF file"),
    (lambda p: str(p / "*.nothing"), "matches no mesh or URDF file"),
])
def test_bad_sources_are_named(tmp_path, make, message):
    with pytest.raises(ValueError, match=message):
        ds.expand_sources([make(tmp_path)])
    with pytest.raises(ValueError) as raised:
        ds.expand_sources([])
    assert str(raised.value) == "sources must be a non-empty list of mesh or URDF files, folders, globs or built-in names."


def test_ids_whose_files_would_collide_are_made_unique(tmp_path):
    """Ids that differ only in case, or in characters a file name cannot keep, would share a Parquet
    file (on a case-insensitive file system): the later one gets ``~2``, keeping its own path."""
    folder = tmp_path / "set"
    folder.mkdir()
    for name in ("M.obj", "a b.obj", "a_b.obj", "m.obj"):
        trimesh.creation.box().export(folder / name)
    objects = ds.expand_sources([str(folder)])
    assert [(o.object_id, os.path.basename(o.path)) for o in objects] == [
        ("set/M", "M.obj"), ("set/a b", "a b.obj"), ("set/a_b~2", "a_b.obj"), ("set/m~2", "m.obj")]
    assert len({o.partition.lower() for o in objects}) == 4


def test_a_file_given_before_its_folder_leaves_the_folders_other_files(tmp_path):
    root = _objects_folder(tmp_path)
    objects = ds.expand_sources([str(root / "b" / "ball.stl"), str(root / "b")])
    assert [o.object_id for o in objects] == ["ball", "b/deep/can"]


def test_bad_sources_have_whole_messages(tmp_path):
    """The messages list the extensions and built-in names, comma-separated."""
    (tmp_path / "empty").mkdir()
    (tmp_path / "x.txt").write_text("x")
    extensions = ".obj, .stl, .ply, .glb, .gltf, .off, .urdf"
    for source, message in (
            (tmp_path / "empty", f"source {str(tmp_path / 'empty')!r} is a folder without mesh or URDF files ({extensions})."),
            (tmp_path / "x.txt",
             f"source {str(tmp_path / 'x.txt')!r} is not a mesh or URDF file (expected one of {extensions})."),
            ("blob", "source 'blob' does not exist (expected a mesh or URDF file, a folder, a glob or one of bunny, "
                     "box, capsule, cylinder, icosphere, cone, torus).")):
        with pytest.raises(ValueError) as raised:
            ds.expand_sources([str(source)])
        assert str(raised.value) == message


def test_double_star_globs_reach_any_depth_and_a_file_counts_once_however_spelled(tmp_path, monkeypatch):
    """``**`` matches folders at any depth (recursive glob); one file given by two spellings of its
    path is one object."""
    root = _objects_folder(tmp_path)
    assert [o.object_id for o in ds.expand_sources([str(root / "**" / "*.ply")])] == ["can"]
    monkeypatch.chdir(root / "b")
    assert [o.path for o in ds.expand_sources(["ball.stl", "./ball.stl", str(root / "b" / "ball.stl")])] == ["ball.stl"]


def test_object_seeds_depend_on_the_run_seed_the_id_and_the_chunk_only():
    seeds = {ds.object_seed(s, i, k) for s in (0, 1) for i in ("a", "b") for k in (0, 1)}
    assert len(seeds) == 8 and all(0 <= s < 2**63 for s in seeds)
    assert ds.object_seed(3, "a/b", 2) == ds.object_seed(3, "a/b", 2)


# ------------------------------------------------------------------ URDF objects


def test_urdf_primitives_are_placed_by_their_origin(tmp_path):
    box = load_urdf(_urdf(tmp_path, "box.urdf", '<box size="0.1 0.2 0.3"/>', xyz="1 2 3", rpy="0 0 1.5707963267948966"))
    np.testing.assert_allclose(box.center, [1, 2, 3], atol=1e-12)
    np.testing.assert_allclose(box.mesh.extents, [0.2, 0.1, 0.3], atol=1e-12)  # yaw by 90 deg swaps x and y
    assert box.torque_scale == pytest.approx(1 / np.sqrt(0.05**2 + 0.1**2 + 0.15**2))
    ball = load_urdf(_urdf(tmp_path, "ball.urdf", '<sphere radius="0.04"/>'))
    assert ball.mesh.volume == pytest.approx(4 / 3 * np.pi * 0.04**3, rel=0.01)
    can = load_urdf(_urdf(tmp_path, "can.urdf", '<cylinder radius="0.02" length="0.1"/>'))
    np.testing.assert_allclose(can.mesh.extents, [0.04, 0.04, 0.1], rtol=1e-9)


def test_urdf_defaults_and_primitive_resolution(tmp_path):
    """Without <origin> an element sits at the link's origin; a mesh without ``scale`` keeps its size;
    a sphere is a level-3 icosphere (1,280 faces) and a cylinder has 32 sides (128 faces)."""
    trimesh.creation.box(extents=(1.0, 2.0, 4.0)).export(tmp_path / "m.obj")
    (tmp_path / "plain.urdf").write_text("<robot><link name='a'><collision><geometry><mesh filename='m.obj'/>"
                                         "</geometry></collision></link></robot>")
    plain = load_urdf(tmp_path / "plain.urdf")
    np.testing.assert_allclose(plain.mesh.bounds, [[-0.5, -1.0, -2.0], [0.5, 1.0, 2.0]], atol=1e-12)
    (tmp_path / "ball.urdf").write_text("<robot><link name='a'><visual><geometry><sphere radius='0.5'/></geometry>"
                                        "</visual></link></robot>")
    (tmp_path / "can.urdf").write_text("<robot><link name='a'><visual><geometry><cylinder radius='0.5' length='2'/>"
                                       "</geometry></visual></link></robot>")
    assert len(load_urdf(tmp_path / "ball.urdf").mesh.faces) == 1280
    assert len(load_urdf(tmp_path / "can.urdf").mesh.faces) == 128


def test_urdf_mesh_scale_and_package_paths(tmp_path):
    (tmp_path / "pkg" / "meshes").mkdir(parents=True)
    (tmp_path / "pkg" / "urdf").mkdir()
    trimesh.creation.box(extents=(1.0, 2.0, 4.0)).export(tmp_path / "pkg" / "meshes" / "m.obj")
    path = _urdf(tmp_path / "pkg" / "urdf", "o.urdf", '<mesh filename="package://pkg/meshes/m.obj" scale="0.01"/>')
    obj = load_object(path)
    np.testing.assert_allclose(obj.mesh.extents, [0.01, 0.02, 0.04], rtol=1e-9)
    assert obj.mesh.volume == pytest.approx(8e-6, rel=1e-9)


@pytest.mark.parametrize("text, message", [
    ("<robot><link name='x'>", "not well-formed XML"),
    ("<sdf/>", "a <robot> element"),
    ("<robot><link name='x'/></robot>", "no link with collision or visual geometry"),
    ("<robot><link name='a'><visual><geometry><box size='1 1 1'/></geometry></visual></link>"
     "<link name='b'><visual><geometry><box size='1 1 1'/></geometry></visual></link></robot>", "2 links"),
    ("<robot><link name='a'><visual><geometry><mesh filename='gone.obj'/></geometry></visual></link></robot>",
     "does not exist"),
    ("<robot><link name='a'><visual><geometry><box size='1 x 1'/></geometry></visual></link></robot>",
     "box size must be 3 finite numbers"),
    ("<robot><link name='a'><visual><geometry><capsule radius='1' length='1'/></geometry></visual></link></robot>",
     "expected mesh, box, sphere or cylinder"),
    ("<robot><link name='a'><visual><geometry></geometry></visual></link></robot>",
     r"bad.urdf': link 'a' visual 1 has an empty <geometry>\.$"),
    ("<robot><link name='a'><collision><geometry><mesh/></geometry></collision></link></robot>",
     r"bad.urdf': link 'a' collision 1 has a <mesh> without a filename\.$"),
    ("<robot><link name='a'><visual><geometry><box/></geometry></visual></link></robot>",
     r"^link 'a' visual 1 box size must be 3 finite numbers; the attribute is missing\.$"),
    ("<robot><link name='a'><visual><geometry><sphere/></geometry></visual></link></robot>",
     r"^link 'a' visual 1 radius must be 1 finite number; the attribute is missing\.$"),
    ("<robot><link name='a'><visual><geometry><cylinder radius='1'/></geometry></visual></link></robot>",
     r"^link 'a' visual 1 length must be 1 finite number; the attribute is missing\.$"),
    ("<robot><link name='a'><visual><geometry><cylinder length='1'/></geometry></visual></link></robot>",
     r"^link 'a' visual 1 radius must be 1 finite number; the attribute is missing\.$"),
    ("<robot><link name='a'><visual><origin xyz='1 2'/><geometry><box size='1 1 1'/></geometry></visual></link></robot>",
     r"^link 'a' visual 1 origin xyz must be 3 finite numbers; got '1 2'\.$"),
    ("<robot><link name='a'><visual><origin rpy='0 nan 0'/><geometry><box size='1 1 1'/></geometry></visual></link>"
     "</robot>", r"^link 'a' visual 1 origin rpy must be 3 finite numbers; got '0 nan 0'\.$"),
])
def test_bad_urdf_files_are_named(tmp_path, text, message):
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    with pytest.raises(ValueError, match=message):
        load_urdf(path)


# ------------------------------------------------------------------ building and reading


def _grasps_of(table) -> Grasp:
    """The grasps of some rows, rebuilt from the stored columns alone."""
    col = lambda name: np.asarray(table.column(name).to_pylist(), dtype=float)
    return Grasp(col("points"), col("normals"), col("friction")[:, None], col("max_force")[:, None],
                 col("min_force")[:, None], col("torque_scale"), col("center"))


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """One small data set, made in this process: three objects, chunks of 64 for one of 150 grasps."""
    folder = tmp_path_factory.mktemp("objects")
    root = _objects_folder(folder)
    out = str(folder / "set")
    manifest = ds.build_dataset([str(root)], out, workers=0, show=False, per_object=150, chunk=64, also=("exact",),
                                also_share=0.05, seed=7)
    return root, out, manifest


def test_rows_are_what_evaluate_gives_for_the_stored_grasps(built):
    _, out, manifest = built
    table = ds.read(out)
    assert table.num_rows == 3 * 150 and manifest["totals"]["rows"] == 450
    for entry in manifest["objects"]:
        assert entry["status"] == "ok" and len(entry["files"]) == 3 and entry["rows"] == 150
    ids = np.asarray(table.column("object_id").to_pylist())
    for object_id in np.unique(ids):
        rows = table.filter(ids == object_id)
        assert rows.column("grasp_index").to_pylist() == list(range(150))
        ev = evaluate(_grasps_of(rows))
        np.testing.assert_array_equal(ev.force_closure, rows.column("force_closure").to_numpy(zero_copy_only=False))
        np.testing.assert_allclose(ev.quality, rows.column("quality").to_numpy(), rtol=1e-12, atol=1e-15)
        labelled = np.array([v is not None for v in rows.column("exact_quality").to_pylist()])
        assert labelled.sum() == 8  # ceil(5 % of 150)
        exact = evaluate(_grasps_of(rows.filter(labelled)), "exact")
        np.testing.assert_allclose(exact.quality, rows.filter(labelled).column("exact_quality").to_numpy(), rtol=1e-9)
    assert set(table.column("contact_type").to_pylist()) == {"hard"}
    assert set(table.column("sound_quality").to_pylist()) == {None}


@pytest.mark.dask
def test_pandas_duckdb_and_dask_read_the_files_unchanged(built):
    duckdb = pytest.importorskip("duckdb")
    pd = pytest.importorskip("pandas")
    _, out, _ = built
    table = ds.read(out)
    frame = pd.read_parquet(os.path.join(out, "objects"))
    assert len(frame) == table.num_rows and list(frame.columns) == table.column_names
    counts = duckdb.sql(f"select object_id, count(*) as n, sum(force_closure::int) as fc from "
                        f"read_parquet('{out}/objects/*.parquet') group by object_id order by object_id").fetchall()
    fc = np.asarray(table.column("force_closure").to_pylist())
    ids = np.asarray(table.column("object_id").to_pylist())
    assert counts == [(i, 150, int(fc[ids == i].sum())) for i in sorted(set(ids))]
    dask_frame = ds.read(out, to="dask", columns=["object_id", "quality"])
    assert dask_frame.npartitions == 9
    assert float(dask_frame.quality.sum().compute()) == pytest.approx(float(np.sum(table.column("quality").to_numpy())))
    assert ds.read(out, to="pandas").shape == frame.shape


def test_summary_counts_and_quantiles(built):
    _, out, _ = built
    result = ds.summary(out)
    table = ds.read(out)
    quality = table.column("quality").to_numpy()
    fc = np.asarray(table.column("force_closure").to_pylist())
    assert result["overall"]["rows"] == 450 and result["failed"] == 0
    assert result["overall"]["force_closure_share"] == pytest.approx(fc.mean())
    assert result["overall"]["quality_q50"] == pytest.approx(np.sort(quality)[224:226].mean())
    assert [o["rows"] for o in result["objects"]] == [150, 150, 150]
    text = ds.format_summary(result)
    assert "all 3 objects" in text and "objects/b/ball" in text


def test_manifest_is_json_with_the_schema_and_options(built):
    _, out, manifest = built
    with open(os.path.join(out, "manifest.json")) as handle:
        on_disk = json.load(handle)
    assert on_disk == json.loads(json.dumps(manifest))
    assert on_disk["options"]["seed"] == 7 and on_disk["options"]["also"] == ["exact"]
    assert [c["name"] for c in on_disk["columns"]] == list(ds.SCHEMA.names)
    metadata = pq.read_schema(os.path.join(out, on_disk["objects"][0]["files"][0])).metadata
    assert metadata[b"ellipgrasp_schema"] == b"1"


@pytest.fixture()
def scheduler_processes(tmp_path):
    """A Dask scheduler and two workers started as separate processes (the ``dask`` command) on
    localhost; yields the scheduler's address."""
    dask = os.path.join(os.path.dirname(sys.executable), "dask")
    address_file = tmp_path / "scheduler.json"
    processes = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                   "--scheduler-file", str(address_file)], stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 60
        while not address_file.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        address = json.loads(address_file.read_text())["address"]
        processes += [subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--host", "127.0.0.1",
                                        "--no-dashboard"], stderr=subprocess.DEVNULL) for _ in range(2)]
        from distributed import Client

        with Client(address) as client:
            client.wait_for_workers(2, timeout=120)
        yield address
    finally:
        for process in reversed(processes):
            process.terminate()
        for process in processes:
            process.wait(timeout=30)


@pytest.mark.dask
def test_the_same_rows_on_every_engine_and_worker_count(built, tmp_path, scheduler_processes):
    """In this process (the fixture), on the embedded cluster of 2 workers, and on a real scheduler
    with two worker processes given by address: the same rows."""
    root, out, _ = built
    expected = ds.read(out).sort_by([("object_id", "ascending"), ("grasp_index", "ascending")])
    settings = dict(per_object=150, chunk=64, also=("exact",), also_share=0.05, seed=7, show=False)
    local = ds.build_dataset([str(root)], str(tmp_path / "local"), workers=2, **settings)
    assert local["engine"]["scheduler"].startswith("tcp://127.0.0.1:")  # loopback only
    assert len(local["engine"]["worker_addresses"]) == 2
    assert all(a.startswith("tcp://127.0.0.1:") for a in local["engine"]["worker_addresses"])
    assert main(["dataset", str(root), "--out", str(tmp_path / "remote"), "--per-object", "150", "--chunk", "64",
                 "--also", "exact", "--also-share", "0.05", "--seed", "7", "--scheduler", scheduler_processes,
                 "--quiet"]) == 0
    remote = ds.read_manifest(str(tmp_path / "remote"))
    assert remote["engine"]["workers"] == 2 and remote["engine"]["scheduler"] == scheduler_processes
    for folder in ("local", "remote"):
        table = ds.read(str(tmp_path / folder)).sort_by([("object_id", "ascending"), ("grasp_index", "ascending")])
        _same_rows(table, expected)


@pytest.mark.dask
def test_the_embedded_cluster_on_real_object_meshes(tmp_path):
    """Four of pybullet_data's random_urdfs objects (URDFs with their OBJ meshes), default engine."""
    pybullet_data = pytest.importorskip("pybullet_data")
    folder = os.path.join(pybullet_data.getDataPath(), "random_urdfs")
    manifest = ds.build_dataset([os.path.join(folder, f"00{k}") for k in range(4)], str(tmp_path / "real"),
                                show=False, per_object=50)
    assert manifest["engine"]["engine"].startswith("dask LocalCluster") and manifest["totals"]["ok"] == 4
    assert [o["object_id"] for o in manifest["objects"]] == [f"00{k}/00{k}" for k in range(4)]
    table = ds.read(str(tmp_path / "real"))
    assert table.num_rows == 200 and set(table.column("units").to_pylist()) == {"metres"}
    extents = [float(np.ptp(np.asarray(p), axis=0).max()) for p in table.column("points").to_pylist()[:50]]
    assert max(extents) < 0.3  # the URDF's 0.015 scale was applied (the raw meshes span about 8 units)


@pytest.mark.dask
def test_a_task_whose_worker_died_is_failed_and_redone_by_the_next_run(tmp_path, monkeypatch):
    """A task whose future raises (as a KilledWorker does once Dask gives up on it) is listed as
    failed and the others are written; rerunning does that task alone."""
    from distributed import LocalCluster

    import ellipgrasp.dataset.engine as engine

    real = engine._guarded

    def dies_on_the_box(task):
        if task.source.object_id == "box":
            raise RuntimeError("worker died")
        return real(task)

    monkeypatch.setattr(engine, "_guarded", dies_on_the_box)
    out = str(tmp_path / "died")
    with LocalCluster(n_workers=1, processes=False, protocol="tcp", host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as cluster:
        manifest = ds.build_dataset(["box", "cylinder"], out, scheduler=cluster.scheduler_address, show=False,
                                    per_object=20)
    assert [(o["object_id"], o["status"]) for o in manifest["objects"]] == [("box", "failed"), ("cylinder", "ok")]
    assert manifest["objects"][0]["error"] == "RuntimeError: worker died"
    monkeypatch.setattr(engine, "_guarded", real)
    again = ds.build_dataset(["box", "cylinder"], out, workers=0, show=False, per_object=20)
    assert again["engine"]["resumed_tasks"] == 1 and again["totals"]["failed"] == 0 and again["totals"]["rows"] == 40


def test_rows_do_not_depend_on_the_other_objects_or_their_order(built, tmp_path):
    root, out, _ = built
    more = ds.build_dataset(["box", str(root)], str(tmp_path / "more"), workers=0, show=False, per_object=150,
                            chunk=64, also=("exact",), also_share=0.05, seed=7)
    assert [o["object_id"] for o in more["objects"]] == ["box", "objects/a/a", "objects/b/ball", "objects/b/deep/can"]
    table = ds.read(str(tmp_path / "more"))
    ours = table.filter(np.asarray(table.column("object_id").to_pylist()) != "box")
    _same_rows(ours, ds.read(out))


def test_parallel_jaws_and_planned_grasps(tmp_path):
    jaws = ds.build_dataset(["box"], str(tmp_path / "jaws"), workers=0, show=False, per_object=40, gripper="parallel",
                            min_force=0.5, also=("sound",), also_share=0.1)
    table = ds.read(str(tmp_path / "jaws"))
    assert jaws["totals"]["rows"] == 40 and set(table.column("contact_type").to_pylist()) == {"soft"}
    widths = np.asarray(table.column("jaw_width").to_pylist())
    points = np.asarray(table.column("points").to_pylist())
    np.testing.assert_allclose(widths, np.linalg.norm(points[:, 0] - points[:, 1], axis=1), rtol=1e-9)
    assert set(table.column("min_force").to_pylist()) == {0.5}
    planned = ds.build_dataset(["box"], str(tmp_path / "plan"), workers=0, show=False, per_object=3, plan=True,
                               plan_rounds=2, fingers=3)
    rows = ds.read(str(tmp_path / "plan"))
    assert planned["totals"]["rows"] == rows.num_rows <= 3
    assert set(rows.column("selection").to_pylist()) == {"planned"} and set(rows.column("contacts").to_pylist()) == {3}
    assert all(rows.column("force_closure").to_pylist())


def test_a_bad_object_is_listed_as_failed_and_the_rest_are_written(tmp_path, capsys):
    root = _objects_folder(tmp_path)
    (root / "b" / "broken.stl").write_bytes(b"garbage that is no STL at all" * 4)
    code = main(["dataset", str(root), "--out", str(tmp_path / "set"), "--per-object", "10", "--workers", "0", "--quiet"])
    captured = capsys.readouterr()
    assert code == 3 and "objects/b/broken" in captured.err and "failed" in captured.err
    manifest = ds.read_manifest(str(tmp_path / "set"))
    failed = [o for o in manifest["objects"] if o["status"] == "failed"]
    assert [o["object_id"] for o in failed] == ["objects/b/broken"] and "STL" in failed[0]["error"]
    assert ds.read(str(tmp_path / "set")).num_rows == 30
    result = ds.summary(str(tmp_path / "set"))  # every object in the manifest's order, the failed one with its error
    assert [(o["object_id"], o["status"], o.get("rows")) for o in result["objects"]] == [
        (o["object_id"], o["status"], 10 if o["status"] == "ok" else None) for o in manifest["objects"]]
    assert manifest["objects"][-1]["status"] == "ok"  # an object after the failed one is still summed up
    assert [o["error"] for o in result["objects"] if o["status"] == "failed"] == [failed[0]["error"]]
    assert result["failed"] == 1 and result["folder"] == str(tmp_path / "set")
    assert result["options"] == manifest["options"] and result["options"]["per_object"] == 10
    assert main(["dataset", "summary", str(tmp_path / "set")]) == 0
    assert "failed: objects/b/broken" in capsys.readouterr().out
    assert main(["dataset", str(root / "b" / "broken.stl"), "--out", str(tmp_path / "none"), "--workers", "0",
                 "--quiet"]) == 3


def test_command_line(tmp_path, capsys):
    out = str(tmp_path / "cli")
    command = ["dataset", "box", "cylinder", "--out", out, "--per-object", "20", "--workers", "0", "--also", "polyhedral",
               "--also-share", "0.1", "--values", "dmin", "--fingers", "3"]
    assert main(command) == 0
    captured = capsys.readouterr()
    assert "wrote" in captured.out and "40 grasps of 2 objects" in captured.out and "2/2" in captured.err
    assert main(["dataset", "summary", out, "--format", "json"]) == 0
    assert json.loads(capsys.readouterr().out)["overall"]["rows"] == 40
    assert set(ds.read(out).column("d1").to_pylist()) == {None}  # verdict and d_min only
    assert main(command + ["--quiet"]) == 0  # the same settings: resumed, nothing redone
    assert capsys.readouterr().out == ""
    assert ds.read_manifest(out)["engine"]["resumed_tasks"] == 2
    assert main(["dataset", "box", "cylinder", "--out", out, "--workers", "0"]) == 2
    assert "other settings (option per_object 20 (now 100))" in capsys.readouterr().err
    assert main(["dataset", "box", "--out", out, "--workers", "0", "--overwrite", "--per-object", "5", "--quiet"]) == 0
    assert ds.read(out).num_rows == 5


def test_a_killed_run_resumes_without_loss_or_repetition(tmp_path):
    """A run in another process, killed once two objects are written, then rerun: the written files
    are kept as they are, a stale partial file is removed, a damaged file is redone, and the rows
    equal those of a run that was never stopped."""
    shapes = ["box", "cylinder", "capsule", "icosphere", "torus"]
    out = tmp_path / "killed"
    args = ["dataset", *shapes, "--out", str(out), "--per-object", "1000", "--also", "exact", "--also-share", "0.05",
            "--workers", "0", "--quiet"]
    run = subprocess.Popen([sys.executable, "-m", "ellipgrasp", *args], stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
    objects = out / "objects"
    deadline = time.monotonic() + 300
    while run.poll() is None and time.monotonic() < deadline:
        if objects.is_dir() and len(list(objects.glob("*.parquet"))) >= 2:
            break
        time.sleep(0.02)
    run.kill()
    run.wait()
    kept = sorted(objects.glob("*.parquet"))
    assert 2 <= len(kept) and not (out / "manifest.json").exists()
    with pytest.raises(ValueError, match="its run did not finish: rerun the same command"):
        ds.summary(str(out))
    stamps = {path.name: path.stat().st_mtime_ns for path in kept}
    (objects / "box.parquet.partial-1").write_bytes(b"half a file")
    damaged = kept[-1]
    damaged.write_bytes(damaged.read_bytes()[:100])
    assert main(args) == 0
    manifest = ds.read_manifest(str(out))
    assert manifest["engine"]["resumed_tasks"] == len(kept) - 1 and manifest["totals"]["rows"] == 5 * 1000
    assert not list(objects.glob("*.partial-*"))
    for path in kept[:-1]:
        assert path.stat().st_mtime_ns == stamps[path.name]  # nothing repeated
    clean = ds.build_dataset(shapes, str(tmp_path / "clean"), workers=0, show=False, per_object=1000, also=("exact",),
                             also_share=0.05)
    assert clean["totals"] == manifest["totals"]
    _same_rows(ds.read(str(out)), ds.read(str(tmp_path / "clean")))


@pytest.mark.parametrize("argv, message", [
    (["dataset", "box"], "--out DIR"),
    (["dataset", "summary"], "takes one folder"),
    (["dataset", "box", "--out", "x", "--gripper", "parallel", "--fingers", "3"], "--fingers is not an option"),
    (["dataset", "box", "--out", "x", "--max-width", "0.1"], "--max-width is not an option"),
    (["dataset", "box", "--out", "x", "--also", "exact,magic"], "also must be one of"),
    (["dataset", "box", "--out", "x", "--min-force", "6"], "min_force must be >= 0 and below max_force"),
    (["dataset", "box", "--out", "x", "--friction", "0"], "friction"),
    (["dataset", "box", "--out", "x", "--preset", "accurate", "--cone", "single"], "give either preset or cone"),
    (["dataset", "box", "--out", "x", "--also-share", "1.5"], "also_share must be a share in (0, 1]"),
    (["dataset", "box", "--out", "x", "--plan", "--min-force", "1"], "min_force must be 0 with plan"),
    (["dataset", "box", "--out", "x", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "workers is an option"),
    (["dataset", "box", "--out", "x", "--scheduler", "127.0.0.1:8786"], "scheduler must be a Dask scheduler address"),
])
def test_bad_arguments_are_one_line(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_reading_refuses_what_is_not_a_data_set(tmp_path, built):
    _, out, _ = built
    with pytest.raises(ValueError, match="has no manifest.json"):
        ds.read(str(tmp_path))
    (tmp_path / "manifest.json").write_text('{"format": "ellipgrasp dataset", "schema_version": "1", '
                                            '"objects": [{"files": ["../secret.parquet"]}]}')
    with pytest.raises(ValueError, match="not a file in objects/"):
        ds.read(str(tmp_path))
    with pytest.raises(ValueError, match="not a column"):
        ds.read(out, columns=["quality", "nope"])


def test_planned_grasps_stack_with_their_centres_and_contact_kinds():
    """Planned single grasps become one batch that keeps each grasp's centre, torsion and soft or hard
    contacts (the planner's grasps differ in all of them only when the objects do; built here)."""
    from ellipgrasp.dataset.labelling import _stacked

    singles = [Grasp([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]], [[0, 0, -1], [0, 0, 1], [-1, 0, 0]], 0.4 + k / 10,
                     2.0 + k, 0.1 * k, torque_scale=1.0 + k, center=[k, -k, 0.5], contact=["soft", "hard", "soft"],
                     torsion=[0.01 * (k + 1), 0.0, 0.02]) for k in range(3)]
    batch = _stacked(singles)
    assert batch.batch_shape == (3,)
    for k, single in enumerate(singles):
        for name in ("points", "normals", "friction", "max_force", "min_force", "torque_scale", "center", "torsion",
                     "soft"):
            np.testing.assert_array_equal(getattr(batch, name)[k], getattr(single, name), err_msg=name)


def test_summary_statistics_and_their_text():
    """_stats: rows, the force-closure share and numpy's linear quantiles, by hand for the qualities
    (-0.1, 0.2, 0.3, 0.5): q10 at position 0.3 is -0.01, q50 0.25, q90 at 2.7 is 0.44; no rows give
    None. The text: one line per object ('-' for missing values), '... N more objects' past the
    limit, the overall line, then the failed objects."""
    from ellipgrasp.dataset.reading import _stats

    stats = _stats(np.array([True, False, True, True]), np.array([0.5, -0.1, 0.2, 0.3]))
    assert stats == pytest.approx({"rows": 4, "force_closure_share": 0.75, "quality_q10": -0.01, "quality_q50": 0.25,
                                   "quality_q90": 0.44})
    empty = _stats(np.array([], dtype=bool), np.array([]))
    assert empty == {"rows": 0, "force_closure_share": None, "quality_q10": None, "quality_q50": None,
                     "quality_q90": None}
    result = {"objects": [{"object_id": "a", "status": "ok", **stats}, {"object_id": "b", "status": "ok", **empty},
                          {"object_id": "c", "status": "failed", "error": "boom"}], "overall": stats}
    lines = [line.rstrip() for line in ds.format_summary(result, limit=1).splitlines()]
    assert lines == ["object              rows  force closure  quality q10  quality q50  quality q90",
                     "------------------  ----  -------------  -----------  -----------  -----------",
                     "a                   4     75.0 %         -0.01        0.25         0.44",
                     "... 1 more objects",
                     "all 2 objects       4     75.0 %         -0.01        0.25         0.44",
                     "failed: c: boom"]
    assert [line.split()[:3] for line in ds.format_summary(result).splitlines()[2:4]] == [["a", "4", "75.0"],
                                                                                          ["b", "0", "-"]]
    assert ds.format_summary(result).splitlines()[3].split()[1:] == ["0", "-", "-", "-", "-"]


def test_a_folder_of_another_run_is_refused_by_its_first_difference_and_cleared_on_overwrite(tmp_path):
    """prepare_folder: a folder whose run.json differs names the first differing setting (schema,
    sources, then each option) or says the record is unreadable; with overwrite it removes the data
    set's own files (Parquet, partial files, manifest, run.json) and nothing else."""
    from ellipgrasp.dataset.resume import prepare_folder

    record = {"schema_version": 3, "sources": ["box"], "options": {"friction": 0.5, "seed": 0}}
    out = str(tmp_path / "set")
    assert prepare_folder(out, record, overwrite=False) is False
    assert prepare_folder(out, record, overwrite=False) is True  # the same record: resume
    for other, words in (({**record, "schema_version": 2}, "schema_version 3 (now 2)"),
                         ({**record, "sources": ["cone"]}, "sources ['box'] (now ['cone'])"),
                         ({**record, "options": {"friction": 0.7, "seed": 0}}, "option friction 0.5 (now 0.7)"),
                         ({**record, "options": {"friction": 0.5, "seed": 0, "extra": 1}}, "option extra None (now 1)")):
        with pytest.raises(ValueError, match=rf"holds a data set made with other settings \({re.escape(words)}\)"):
            prepare_folder(out, other, overwrite=False)
    objects = tmp_path / "set" / "objects"
    for name in ("a.parquet", "b.parquet.partial-7", "notes.txt"):
        (objects / name).write_text("x")
    (tmp_path / "set" / "manifest.json").write_text("{}")
    (tmp_path / "set" / "run.json").write_text("not json")
    with pytest.raises(ValueError, match=r"\(its run.json is unreadable\)"):
        prepare_folder(out, record, overwrite=False)
    assert prepare_folder(out, record, overwrite=True) is False
    assert sorted(os.listdir(objects)) == ["notes.txt"]
    assert sorted(os.listdir(tmp_path / "set")) == ["objects", "run.json"]
