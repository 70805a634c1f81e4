"""Reading answers: JSON extraction, entry checks, coordinate conventions, the prompt data."""

from __future__ import annotations

import math

import numpy as np
import pytest
from seeder_helpers import on_object_pixel, table_pixel

from seededgrasp.seeders.answer import (
    AnswerProblem,
    extract_json,
    project_entry,
    read_entry,
)
from seededgrasp.seeders.prompt import (
    Convention,
    Image,
    answer_schema,
    build_request,
    encode_image,
    prompt_data,
    smart_resize,
)

IMG = Image(b"", "image/png", 504, 504)


@pytest.mark.parametrize(
    "text",
    [
        '{"1": {"coords": [1, 2]}}',
        '```json\n{"1": {"coords": [1, 2]}}\n```',
        'Here you go:\n```\n{"1": {"coords": [1, 2]}}\n```\nthanks',
        'The answer is {"1": {"coords": [1, 2]}} as asked.',
        'not this {broken, but {"1": {"coords": [1, 2]}}',
    ],
)
def test_extract_json(text):
    assert extract_json(text) == {"1": {"coords": [1, 2]}}


@pytest.mark.parametrize(
    "text, msg",
    [
        ("", "empty"),
        (None, "empty"),
        ("no json at all", "no JSON"),
        ('{"1": {"coords": [1, 2]', "not valid JSON"),
        ("[1, 2]", "no JSON"),
    ],
)
def test_extract_json_problems(text, msg):
    with pytest.raises(AnswerProblem, match=msg):
        extract_json(text)


def test_read_entry_checks_and_maps():
    norm = Convention("norm1000")
    e = read_entry(
        {"2": {"object": "mug", "coords": [250, 1000], "explanation": "rim"}}, 2, 2, norm, IMG
    )
    assert (e.y, e.x, e.object, e.explanation) == (250, 1000, "mug", "rim")
    assert read_entry({"coords": [1, 2]}, 1, 1, norm, IMG).x == 2  # lone entry, one scene
    for ans, msg in [
        ({"1": {"coords": [1, 2]}}, "scene 2 has no entry"),
        ({"2": {"coords": [1]}}, "two numbers"),
        ({"2": {"coords": ["1", "2"]}}, "two numbers"),
        ({"2": {"coords": [True, 2]}}, "two numbers"),
        ({"2": {"coords": [-1, 2]}}, "outside the image"),
        ({"2": {"coords": [10, 1000.5]}}, "outside the image"),
        ({"2": "here"}, "must be an object"),
    ]:
        with pytest.raises(AnswerProblem, match=msg):
            read_entry(ans, 2, 2, norm, IMG)
    qwen = Convention("qwen")
    e = read_entry({"1": {"coords": [126, 378]}}, 1, 1, qwen, IMG)
    assert (e.y, e.x) == pytest.approx((250.0, 750.0))  # 126 / 504, 378 / 504
    with pytest.raises(AnswerProblem, match="y in 0..504"):
        read_entry({"1": {"coords": [600, 10]}}, 1, 1, qwen, IMG)


def test_smart_resize_follows_qwens_rule():
    assert smart_resize(512, 512) == (504, 504)  # round(512 / 28) = 18 -> 18 * 28
    for h, w in [(512, 512), (480, 640), (1080, 1920), (4000, 3000), (30, 40), (28, 5000)]:
        hs, ws = smart_resize(h, w)
        assert hs % 28 == 0 and ws % 28 == 0
        assert 56 * 56 <= hs * ws <= 28 * 28 * 1280
        assert math.isclose(hs / ws, h / w, rel_tol=0.25) or min(hs, ws) == 28
        assert smart_resize(hs, ws) == (hs, ws)  # already-resized images are left alone


def test_prompt_data_and_request(two_scenes):
    data = prompt_data()
    system = data["system"]
    assert "{coordinate_rule}" in system and '"<scene_number>"' in system
    req = build_request([s.bev_rgb for s in two_scenes], ["a", " b "], Convention("norm1000"))
    assert req.turns[0][0] == "user"
    parts = req.turns[0][1]
    assert parts[0] == "Scene number 1: Object description: a"
    assert parts[2] == "Scene number 2: Object description: b"
    assert isinstance(parts[1], Image) and parts[1].data_url().startswith("data:image/png;base64,")
    assert req.schema == answer_schema(2) and req.schema["required"] == ["1", "2"]
    with pytest.raises(Exception, match="empty instruction"):
        build_request([two_scenes[0].bev_rgb], ["  "], Convention())
    jpg = encode_image(two_scenes[0].bev_rgb, fmt="jpeg")
    assert jpg.mime == "image/jpeg" and jpg.data[:2] == b"\xff\xd8"


def test_project_entry(scene):
    from seededgrasp.seeders.answer import Entry

    y, x = on_object_pixel(scene, 2)
    hit = project_entry(scene, Entry(y, x, "", "", (y, x)), 1, 0.02)
    assert hit.label == 2 and hit.distance < 0.02
    ty, tx = table_pixel(scene)
    with pytest.raises(AnswerProblem, match="off every object"):
        project_entry(scene, Entry(ty, tx, "", "", (ty, tx)), 1, 0.02)
    with pytest.raises(AnswerProblem, match="not on the surface"):
        project_entry(scene, Entry(y, x, "", "", (y, x)), 1, hit.distance / 2)
    assert np.isfinite(hit.point).all()
