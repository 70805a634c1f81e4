"""`export-model --pin BAD` is refused before the model is written (issue 16, class 3)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from seededgrasp.cli import main

SHIPPED = Path(__file__).parents[2] / "src" / "seededgrasp" / "pretrained" / "cpu-small.pt"


def _export(tmp_path, capsys, pin: Path) -> tuple[int, list[str], Path]:
    out = tmp_path / "out" / "model.pt"
    with pytest.raises(SystemExit) as code:
        main(["export-model", "--checkpoint", str(SHIPPED), "--out", str(out), "--pin", str(pin)])
    return code.value.code, capsys.readouterr().err.strip().splitlines(), out


@pytest.mark.parametrize(
    ("content", "match"),
    [
        (b"", "is not valid JSON"),
        (b"{not json", "is not valid JSON"),
        (b"\xff\xfe", "is not valid JSON"),
        (b"[1, 2]", "holds a JSON list, not an object"),
        (b"null", "holds a JSON NoneType"),
        (b'"default.json"', "holds a JSON str"),
    ],
)
def test_a_bad_pin_file_is_refused_before_the_model_is_written(tmp_path, capsys, content, match):
    pin = tmp_path / "default.json"
    pin.write_bytes(content)
    code, err, out = _export(tmp_path, capsys, pin)
    assert code == 2 and len(err) == 1 and match in err[0] and str(pin) in err[0]
    assert not out.exists() and not out.parent.exists()
    assert pin.read_bytes() == content


def test_a_pin_that_is_a_folder_or_missing(tmp_path, capsys):
    code, err, out = _export(tmp_path, capsys, tmp_path)
    assert code == 2 and "is a folder, not a file" in err[0] and not out.exists()
    code, err, out = _export(tmp_path, capsys, tmp_path / "nope.json")
    assert code == 2 and "does not exist" in err[0] and not out.exists()


def test_a_good_pin_is_updated(tmp_path, capsys):
    pin = tmp_path / "default.json"
    pin.write_text(json.dumps({"file": "old.pt", "note": "kept"}))
    code = 0
    out = tmp_path / "model.pt"
    main_args = ["export-model", "--checkpoint", str(SHIPPED), "--out", str(out), "--pin", str(pin)]
    with pytest.raises(SystemExit) as exit_:
        main(main_args)
    code = exit_.value.code
    d = json.loads(pin.read_text())
    assert code == 0 and d["file"] == "model.pt" and d["note"] == "kept" and out.is_file()
    assert d["size"] == out.stat().st_size
