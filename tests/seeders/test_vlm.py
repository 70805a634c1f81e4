"""The VLM seeder through the real SDKs against a local fake server: the exact request sent
and every failure path, for Gemini (google-genai) and OpenAI-compatible (openai) endpoints."""

from __future__ import annotations

import base64
import io
import json
import logging
import time

import numpy as np
import pytest
from PIL import Image
from seeder_helpers import answer, on_object_pixel, table_pixel

import seededgrasp.seeders as seeders
from seededgrasp.errors import SeededGraspError
from seededgrasp.seeders.prompt import prompt_data, smart_resize
from seededgrasp.seeders.vlm import VLMAnswerError

KEY = "sk-test-5ecret-k3y-9999"
APIS = ["gemini", "openai"]


def make(api: str, fake, **kw):
    base = fake.url if api == "gemini" else fake.url + "/v1"
    opts = {"api_key": KEY, "base_url": base, "backoff_s": 0.001, "retries": 2, **kw}
    return seeders.get(f"vlm:{api}", **opts)


def sent_parts(req: dict) -> tuple[str, list[str], list[np.ndarray]]:
    """(system text, user texts, decoded user images) of a recorded request, either API."""
    body = req["body"]
    texts, images = [], []
    if req["api"] == "gemini":
        system = body["systemInstruction"]["parts"][0]["text"]
        for part in body["contents"][0]["parts"]:
            if "text" in part:
                texts.append(part["text"])
            else:
                blob = part.get("inlineData") or part["inline_data"]
                assert (blob.get("mimeType") or blob.get("mime_type")) == "image/png"
                images.append(_png(base64.urlsafe_b64decode(blob["data"])))  # proto JSON bytes
    else:
        msgs = body["messages"]
        assert [m["role"] for m in msgs[:2]] == ["system", "user"]
        system = msgs[0]["content"]
        for part in msgs[1]["content"]:
            if part["type"] == "text":
                texts.append(part["text"])
            else:
                url = part["image_url"]["url"]
                head, data = url.split(",", 1)
                assert head == "data:image/png;base64"
                images.append(_png(base64.b64decode(data)))
    return system, texts, images


def _png(data: bytes) -> np.ndarray:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))


@pytest.mark.parametrize("api", APIS)
def test_request_is_the_method_prompt_and_the_seed_lands_on_the_object(api, fake, scene):
    y, x = on_object_pixel(scene, 1)
    fake.script = [answer({1: (y, x)}, obj="bowl")]
    seed = make(api, fake).seed(scene, "the orange bowl")
    assert len(fake.requests) == 1
    req = fake.requests[0]
    if api == "gemini":
        assert req["path"] == "/v1beta/models/gemini-2.5-flash:generateContent"
        assert req["headers"]["x-goog-api-key"] == KEY
        gen = req["body"]["generationConfig"]
        assert gen["responseMimeType"] == "application/json"
        schema = gen["responseSchema"]
        assert schema["required"] == ["1"] and "coords" in schema["properties"]["1"]["properties"]
    else:
        assert req["path"] == "/v1/chat/completions"
        assert req["headers"]["authorization"] == f"Bearer {KEY}"
        assert req["body"]["model"] == "gpt-4o"
        fmt = req["body"]["response_format"]
        assert fmt["type"] == "json_schema"
        assert fmt["json_schema"]["schema"]["required"] == ["1"]
    system, texts, images = sent_parts(req)
    expected_system = prompt_data()["system"].replace(
        "{coordinate_rule}", prompt_data()["coordinate_rules"]["norm1000"]
    )
    assert system == expected_system
    for words in (
        "robotic manipulation specialist",
        "0..1000",
        "Collision-free",
        "surface",
        "standard-size gripper",
        "Valid JSON",
        '"coords": [y, x]',
    ):
        assert words in system
    assert texts == ["Scene number 1: Object description: the orange bowl"]
    assert len(images) == 1 and np.array_equal(images[0], scene.bev_rgb)  # lossless, same size
    # the seed: the answered pixel, projected onto the bowl's cloud points
    assert seed.pixel == pytest.approx((y, x))
    assert seed.label == 1 and scene.labels[seed.index] == 1
    assert seed.object == scene.objects[1].id and seed.object_name == scene.objects[1].name
    assert seed.seeder == f"vlm:{api}/{'gemini-2.5-flash' if api == 'gemini' else 'gpt-4o'}"
    assert json.loads(seed.raw)["1"]["coords"] == [y, x]
    assert seed.explanation == "bowl: stable"
    hit = scene.pixel_to_point(y, x)
    assert seed.index == hit.index and np.allclose(seed.point, scene.points[hit.index])
    json.dumps(seed.to_json())


@pytest.mark.parametrize("api", APIS)
def test_several_scenes_in_one_request(api, fake, two_scenes):
    a, b = two_scenes
    pa, pb = on_object_pixel(a, 0), on_object_pixel(b, 2)
    fake.script = [answer({1: pa, 2: pb})]
    seeds = make(api, fake).seed_many([a, b], ["first thing", "second thing"])
    assert len(fake.requests) == 1
    _, texts, images = sent_parts(fake.requests[0])
    assert texts == [
        "Scene number 1: Object description: first thing",
        "Scene number 2: Object description: second thing",
    ]
    assert np.array_equal(images[0], a.bev_rgb) and np.array_equal(images[1], b.bev_rgb)
    assert [s.label for s in seeds] == [0, 2]
    assert seeds[0].pixel == pytest.approx(pa) and seeds[1].pixel == pytest.approx(pb)


@pytest.mark.parametrize("api", APIS)
def test_fenced_json_with_prose_is_read(api, fake, scene):
    y, x = on_object_pixel(scene, 2)
    fake.script = ["Sure! Here is my answer:\n```json\n" + answer({1: (y, x)}) + "\n```\nDone."]
    seed = make(api, fake).seed(scene, "it")
    assert seed.label == 2 and len(fake.requests) == 1
    assert seed.raw.startswith("Sure!")


@pytest.mark.parametrize("api", APIS)
def test_malformed_json_then_good_reask(api, fake, scene):
    y, x = on_object_pixel(scene, 0)
    fake.script = ['{"1": {"object": "mug", "coords": [12, ', answer({1: (y, x)})]
    seed = make(api, fake).seed(scene, "the mug")
    assert seed.label == 0 and len(fake.requests) == 2
    body = fake.requests[1]["body"]
    if api == "gemini":
        roles = [c["role"] for c in body["contents"]]
        last = body["contents"][-1]["parts"][0]["text"]
        previous = body["contents"][1]["parts"][0]["text"]
    else:
        roles = [m["role"] for m in body["messages"]][1:]
        last = body["messages"][-1]["content"][0]["text"]
        previous = body["messages"][2]["content"]
    assert roles == (
        ["user", "model", "user"] if api == "gemini" else ["user", "assistant", "user"]
    )
    assert previous.startswith('{"1": {"object": "mug"')  # the bad answer is shown back
    assert "not valid JSON" in last and "Answer again" in last


@pytest.mark.parametrize("api", APIS)
def test_coords_out_of_range_twice_is_an_error_with_raw(api, fake, scene):
    bad = answer({1: (1200.0, 40.0)})
    fake.script = [bad, bad]
    with pytest.raises(VLMAnswerError, match="outside the image") as err:
        make(api, fake).seed(scene, "the mug")
    assert err.value.raw == [bad, bad] and len(fake.requests) == 2
    assert "1200" in json.dumps(fake.requests[1]["body"])  # the problem is stated


@pytest.mark.parametrize("api", APIS)
def test_off_object_twice_is_an_error(api, fake, scene):
    off = answer({1: table_pixel(scene)})
    fake.script = [off, off]
    with pytest.raises(SeededGraspError, match="off every object"):
        make(api, fake).seed(scene, "the mug")
    assert len(fake.requests) == 2
    assert "off every object" in json.dumps(fake.requests[1]["body"])


@pytest.mark.parametrize("api", APIS)
def test_batch_reask_keeps_the_good_scene(api, fake, two_scenes):
    a, b = two_scenes
    first = answer({1: on_object_pixel(a, 1), 2: table_pixel(b)})
    second = answer({1: table_pixel(a), 2: on_object_pixel(b, 3)})  # scene 1 ignored now
    fake.script = [first, second]
    sa, sb = make(api, fake).seed_many([a, b], ["x", "y"])
    assert (sa.label, sb.label) == (1, 3)
    assert sa.raw == first and sb.raw == second
    assert "scene 2" in json.dumps(fake.requests[1]["body"])


@pytest.mark.parametrize("api", APIS)
def test_429_then_success_retries_with_backoff(api, fake, scene):
    delays: list[float] = []
    fake.script = [("status", 429), ("status", 503), answer({1: on_object_pixel(scene, 1)})]
    seed = make(api, fake, sleep=delays.append).seed(scene, "bowl")
    assert seed.label == 1 and len(fake.requests) == 3
    assert delays == [0.001, 0.002]  # exponential


@pytest.mark.parametrize("api", APIS)
def test_500s_exhausted(api, fake, scene, caplog):
    fake.script = [("status", 500)] * 5
    with pytest.raises(SeededGraspError, match=r"failed 3 time\(s\) \(HTTP 500") as err:
        make(api, fake).seed(scene, "bowl")
    assert len(fake.requests) == 3  # first try + retries=2, the SDKs' own retries are off
    assert KEY not in str(err.value)  # the server echoed the key in its error body


@pytest.mark.parametrize("api", APIS)
@pytest.mark.parametrize("code", [401, 403])
def test_bad_key_fails_at_once(api, code, fake, scene):
    fake.script = [("status", code)] * 3
    with pytest.raises(SeededGraspError, match=f"API key was refused \\(HTTP {code}\\)") as err:
        make(api, fake).seed(scene, "bowl")
    assert len(fake.requests) == 1
    assert KEY not in str(err.value)


@pytest.mark.parametrize("api", APIS)
def test_timeout(api, fake, scene):
    good = answer({1: on_object_pixel(scene, 1)})
    fake.script = [("sleep", 0.2, good)]
    assert make(api, fake, timeout_s=5, retries=1).seed(scene, "bowl").label == 1
    fake.script = [("sleep", 1.5, good)] * 2
    t0 = time.monotonic()
    with pytest.raises(SeededGraspError, match=r"no answer within timeout_s=0.3 s \(the whole"):
        make(api, fake, timeout_s=0.3, retries=1).seed(scene, "bowl")
    assert time.monotonic() - t0 < 1.0  # the deadline, not the server, ends the wait


@pytest.mark.parametrize("api", APIS)
def test_a_trickling_server_is_cut_off_at_timeout_s_retries_included(api, fake, scene):
    """One byte every 0.1 s never trips a read timeout; the whole request still ends on time
    (issue 16: a trickling server was waited on a minute past --timeout-s)."""
    fake.script = [("trickle", 0.1, 100)] * 3
    t0 = time.monotonic()
    with pytest.raises(SeededGraspError, match="no answer within timeout_s=1 s") as err:
        make(api, fake, timeout_s=1.0, retries=2).seed(scene, "bowl")
    assert time.monotonic() - t0 < 2.0
    assert "\n" not in str(err.value) and len(fake.requests) == 1


@pytest.mark.parametrize("api", APIS)
def test_backoff_never_sleeps_past_the_deadline(api, fake, scene):
    slept: list[float] = []
    fake.script = [("status", 503)] * 3
    with pytest.raises(SeededGraspError, match="no answer within timeout_s=0.5 s.*last: HTTP 503"):
        make(api, fake, timeout_s=0.5, retries=2, backoff_s=10, sleep=slept.append).seed(
            scene, "bowl"
        )
    assert slept == [] and len(fake.requests) == 1


@pytest.mark.parametrize("api", APIS)
@pytest.mark.parametrize("body", [b"<html>login page</html>", b"", b'{"unexpected": 1}'])
def test_an_answer_that_is_not_the_api_names_the_cause_not_http_none(api, fake, scene, body):
    fake.script = [("raw", 200, body)] * 3
    with pytest.raises(SeededGraspError) as err:
        make(api, fake, retries=0).seed(scene, "bowl")
    msg = str(err.value)
    assert "HTTP None" not in msg and "\n" not in msg and KEY not in msg


@pytest.mark.parametrize("bad", [0, -1, float("inf"), float("nan")])
def test_timeout_must_be_a_positive_number(bad):
    with pytest.raises(SeededGraspError, match="--timeout-s must be a number > 0"):
        seeders.get("vlm:openai", api_key=KEY, base_url="http://127.0.0.1:9/v1", timeout_s=bad)


@pytest.mark.parametrize("api", APIS)
def test_key_never_logged_nor_in_errors(api, fake, scene, caplog):
    caplog.set_level(logging.DEBUG)
    fake.script = [("status", 429), ("status", 500), ("status", 500), ("status", 401)]
    with pytest.raises(SeededGraspError) as e1:
        make(api, fake).seed(scene, "bowl")
    with pytest.raises(SeededGraspError) as e2:
        make(api, fake).seed(scene, "bowl")
    fake.script = [KEY + " " + answer({1: table_pixel(scene)})] * 2  # a model echoing the key
    with pytest.raises(VLMAnswerError) as e3:
        make(api, fake).seed(scene, "bowl")
    assert len(caplog.records) > 0
    for text in (caplog.text, str(e1.value), str(e2.value), str(e3.value), *e3.value.raw):
        assert KEY not in text
    assert "***" in e3.value.raw[0]


def test_missing_key_names_the_variables(monkeypatch):
    for var in ("GEMINI_API_KEY", "GOOGLE_API_KEY", "OPENAI_API_KEY", "DASHSCOPE_API_KEY"):
        monkeypatch.delenv(var, raising=False)
    with pytest.raises(SeededGraspError, match="GEMINI_API_KEY or GOOGLE_API_KEY"):
        seeders.get("vlm:gemini")
    with pytest.raises(SeededGraspError, match="DASHSCOPE_API_KEY"):
        seeders.get("vlm:qwen")
    monkeypatch.setenv("OPENAI_API_KEY", KEY)
    monkeypatch.setenv("OPENAI_BASE_URL", "http://127.0.0.1:9/v1")
    s = seeders.get("vlm:openai/gpt-4.1-mini")
    assert s.name == "vlm:openai/gpt-4.1-mini" and s.client.base_url == "http://127.0.0.1:9/v1"
    assert KEY not in repr(s)
    assert seeders.get("vlm:ollama").client.base_url == "http://localhost:11434/v1"  # no key


def test_env_key_and_url_reach_the_server(monkeypatch, fake, scene):
    monkeypatch.setenv("GEMINI_API_KEY", KEY)
    monkeypatch.setenv("GEMINI_BASE_URL", fake.url)
    fake.script = [answer({1: on_object_pixel(scene, 1)})]
    assert seeders.get("vlm:gemini/gemini-2.5-pro").seed(scene, "bowl").label == 1
    assert fake.requests[0]["path"] == "/v1beta/models/gemini-2.5-pro:generateContent"
    assert fake.requests[0]["headers"]["x-goog-api-key"] == KEY


@pytest.mark.parametrize("provider", ["qwen", "vllm"])
def test_qwen_answers_absolute_pixels_of_the_resized_image(provider, fake, scene):
    h, w = scene.bev_rgb.shape[:2]
    hs, ws = smart_resize(h, w)
    y, x = on_object_pixel(scene, 1)  # 0..1000 of the original image
    qy, qx = y / 1000 * hs, x / 1000 * ws  # what Qwen says in the image it was sent
    fake.script = [answer({1: (qy, qx)})]
    seed = seeders.get(f"vlm:{provider}", api_key=KEY, base_url=fake.url + "/v1").seed(
        scene, "bowl"
    )
    system, _, images = sent_parts(fake.requests[0])
    assert images[0].shape == (hs, ws, 3) and (hs % 28, ws % 28) == (0, 0)
    assert "0..1000" not in system and "pixels of the image as you see it" in system
    assert seed.pixel == pytest.approx((y, x)) and seed.label == 1
    # a Qwen answer past the resized image is out of range, though it is < 1000
    fake.script = [answer({1: (hs + 5.0, 10.0)})] * 2
    with pytest.raises(VLMAnswerError, match=f"y in 0..{hs}"):
        seeders.get(f"vlm:{provider}", api_key=KEY, base_url=fake.url + "/v1").seed(scene, "b")
