import json
import os
from pathlib import Path

import numpy as np
import pytest

from prunebot.errors import (
    AssetNotFoundError,
    ExportError,
    InputOverwriteError,
    OutputPathError,
    OutputValueError,
    PlanFolderError,
    TargetFileError,
)
from prunebot.formats.json_files import read_json, write_json
from prunebot.formats.output_paths import (
    check_output_file,
    check_output_folder,
    file_name_part,
    refuse_input_folder,
    refuse_input_overwrite,
)


def test_read_json_names_the_file_and_raises_the_given_error(tmp_path: Path) -> None:
    path = tmp_path / "a.json"
    with pytest.raises(AssetNotFoundError, match="targets file .*a.json does not exist"):
        read_json(path, what="targets file")
    path.write_bytes(b"\xff\xfe")
    with pytest.raises(TargetFileError, match="not UTF-8 text"):
        read_json(path, what="targets file", error=TargetFileError)
    path.write_text("[1, 2")
    with pytest.raises(TargetFileError, match="not valid JSON"):
        read_json(path, what="targets file", error=TargetFileError)
    path.write_text('{"a": [1, 2]}')
    assert read_json(path, what="targets file") == {"a": [1, 2]}


def test_an_output_that_is_an_input_is_refused(tmp_path: Path) -> None:
    coco = tmp_path / "gt.json"
    with pytest.raises(InputOverwriteError, match="same file as --coco") as raised:
        refuse_input_overwrite({"--out": tmp_path / "x" / ".." / "gt.json"}, {"--coco": coco})
    assert isinstance(raised.value, OutputPathError) and isinstance(raised.value, ExportError)
    with pytest.raises(InputOverwriteError, match="would overwrite the input file"):
        refuse_input_overwrite([coco], [None, coco])
    refuse_input_overwrite([tmp_path / "other.json"], [coco])


def test_an_output_folder_that_is_or_holds_an_input_is_refused(tmp_path: Path) -> None:
    config = tmp_path / "cfg" / "sim.yaml"
    with pytest.raises(InputOverwriteError, match="holds the input"):
        refuse_input_folder(tmp_path / "cfg", [config])
    with pytest.raises(InputOverwriteError, match="is the input"):
        refuse_input_folder(tmp_path / "cfg", {"the scene": tmp_path / "cfg"}, holding=False)
    refuse_input_folder(tmp_path, [config], holding=False)
    refuse_input_folder(tmp_path / "out", [config, None])


def test_write_json_is_strict_and_names_the_field(tmp_path: Path) -> None:
    path = tmp_path / "plan.json"
    write_json(path, {"cuts": [{"id": "a", "t": 1.5}]}, indent=2, end="\n")
    assert path.read_text() == json.dumps({"cuts": [{"id": "a", "t": 1.5}]}, indent=2) + "\n"
    bad = {"cuts": [{"id": "a"}, {"search": {"position_on_cane": float("nan")}}]}
    with pytest.raises(
        OutputValueError, match=r"plan.json: cuts\[1\].search.position_on_cane is nan"
    ):
        write_json(path, bad)
    with pytest.raises(OutputValueError, match=r"plan.json: rate is inf"):
        write_json(path, {"rate": np.float64("inf")})
    with pytest.raises(OutputValueError, match="plan.json: cannot be written as JSON"):
        write_json(path, {"q": np.float32(1.0)})
    assert json.loads(path.read_text()) == {"cuts": [{"id": "a", "t": 1.5}]}
    assert [p.name for p in tmp_path.iterdir()] == ["plan.json"]


def test_a_hard_link_of_an_input_is_the_input(tmp_path: Path) -> None:
    source = tmp_path / "gt.json"
    source.write_text("{}")
    link = tmp_path / "points.json"
    os.link(source, link)
    with pytest.raises(InputOverwriteError, match="is the same file as --coco"):
        refuse_input_overwrite({"--out": link}, {"--coco": source})


def test_an_output_that_cannot_be_written_is_refused_before_anything_runs(tmp_path: Path) -> None:
    a_file = tmp_path / "vine.json"
    a_file.write_text("{}")
    with pytest.raises(OutputPathError, match="output file --out .* is a folder"):
        refuse_input_overwrite({"--out": tmp_path}, [])
    with pytest.raises(OutputPathError, match=r"lies under .*vine.json, which is a file"):
        refuse_input_overwrite({"--out": a_file / "x" / "points.json"}, [])
    with pytest.raises(OutputPathError, match="exists and is not a folder"):
        refuse_input_folder(a_file, [])
    with pytest.raises(OutputPathError, match="which is a file"):
        refuse_input_folder(a_file / "plan", [])
    check_output_folder(tmp_path / "new" / "plan")  # not there yet: fine
    check_output_file(tmp_path / "new" / "plan.json")


def test_strict_json_reading_names_the_non_finite_field(tmp_path: Path) -> None:
    path = tmp_path / "plan.json"
    path.write_text('{"cuts": [{"t": 1.0}, {"t": NaN}], "rate_hz": Infinity}')
    with pytest.raises(PlanFolderError, match=r"plan.json: cuts\[1\].t is nan; expected a finite"):
        read_json(path, what="plan file", error=PlanFolderError)


def test_an_id_becomes_one_safe_piece_of_a_file_name() -> None:
    assert file_name_part("left/pp3") == "left_pp3"
    assert file_name_part("pp12") == "pp12"
    assert file_name_part("../../etc") == "_._.._etc"
    assert file_name_part(".hidden") == "_hidden"
    assert file_name_part("a b\\c:d") == "a_b_c_d"
    assert file_name_part("") == "_"
