"""Reading a data set back (without a cluster): as a table, a pandas or a lazy Dask frame, some
columns, a data set whose objects all failed, and the messages for files that are missing, not
Parquet or of another schema."""

import os
import shutil

import pytest

pq = pytest.importorskip("pyarrow.parquet")

import ellipgrasp.dataset as ds  # noqa: E402
from ellipgrasp.dataset.schema import SCHEMA  # noqa: E402


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """A data set of 3 grasps of each of a box and a cylinder, and one whose only object failed."""
    root = tmp_path_factory.mktemp("read")
    ds.build_dataset(["box", "cylinder"], str(root / "good"), workers=0, show=False, per_object=3, fingers=3)
    broken = root / "broken.obj"
    broken.write_text("this is not a mesh\n")
    ds.build_dataset([str(broken)], str(root / "failed"), workers=0, show=False, per_object=3)
    return root


def test_the_rows_read_as_a_table_a_pandas_frame_or_some_columns(made):
    good = str(made / "good")
    table = ds.read(good)
    assert table.num_rows == 6 and table.schema.names == SCHEMA.names
    pandas = pytest.importorskip("pandas")
    frame = ds.read(good, to="pandas")
    assert isinstance(frame, pandas.DataFrame) and list(frame.columns) == SCHEMA.names and len(frame) == 6
    assert ds.read(good, columns=["quality", "object_id"]).column_names == ["quality", "object_id"]


def test_the_dask_frame_has_one_partition_per_file_and_the_columns_asked_for(made):
    pytest.importorskip("dask.dataframe")
    frame = ds.read(str(made / "good"), to="dask", columns=["object_id", "quality"])
    assert frame.npartitions == 2 and list(frame.columns) == ["object_id", "quality"]  # lazy: nothing computed
    assert list(ds.read(str(made / "good"), to="dask").columns) == SCHEMA.names


def test_a_data_set_whose_objects_all_failed_reads_empty_or_says_why(made):
    failed = str(made / "failed")
    assert ds.read(failed).num_rows == 0 and ds.read(failed).schema.names == SCHEMA.names
    assert ds.read(failed, columns=["quality"]).column_names == ["quality"]
    pytest.importorskip("dask.dataframe")
    with pytest.raises(ValueError) as raised:
        ds.read(failed, to="dask")
    assert str(raised.value) == f"dataset {failed!r} has no rows (every object failed); nothing to read."


def test_bad_reading_arguments_have_whole_messages(made):
    good = str(made / "good")
    with pytest.raises(ValueError) as raised:
        ds.read(good, to="csv")
    assert str(raised.value) == "to must be 'arrow', 'pandas' or 'dask'; got 'csv'."
    with pytest.raises(ValueError) as raised:
        ds.read(good, columns=["quality", "zeta", "alpha"])
    assert str(raised.value) == f"columns: 'alpha' is not a column of the data set; expected some of {', '.join(SCHEMA.names)}."


@pytest.fixture
def copy(made, tmp_path):
    """A copy of the good data set and the path of its first file."""
    folder = str(tmp_path / "copy")
    shutil.copytree(made / "good", folder)
    return folder, os.path.join(folder, "objects", "box.parquet")


def test_a_listed_file_that_is_missing_is_named(copy):
    folder, first = copy
    os.remove(first)
    with pytest.raises(ValueError) as raised:
        ds.read(folder)
    assert str(raised.value) == f"dataset {folder!r}: objects/box.parquet is listed in the manifest but missing."


def test_a_file_that_is_not_parquet_or_of_another_schema_is_named(copy):
    folder, first = copy
    table = pq.read_table(first)
    pq.write_table(table.replace_schema_metadata({}), first)
    with pytest.raises(ValueError) as raised:
        ds.read(folder)
    assert str(raised.value) == f"dataset file {first!r} was not written with schema version 1."
    with open(first, "wb") as handle:
        handle.write(b"not parquet at all")
    with pytest.raises(ValueError) as raised:
        ds.read(folder)
    assert str(raised.value).startswith(f"dataset file {first!r} is not readable Parquet: ")
