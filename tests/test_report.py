"""The reproduction report, built with the quick preset, in a real browser."""

import json

import pytest

from drake_ivc.experiments.reproduce import reproduce

from .browser import errors, open_page

REPLAY_LINKS = """() => Array.from(document.querySelectorAll('a.replay'))
  .map((a) => a.getAttribute('href'))"""
IMAGES = """() => Array.from(document.images).map((im) => [im.getAttribute('src'),
  im.complete && im.naturalWidth > 0])"""


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    folder = tmp_path_factory.mktemp("report")
    claims = reproduce(output=folder, preset="quick", workers=2, log=lambda m: None)
    return folder, claims


def test_page_loads_without_errors_and_every_image_resolves(report):
    folder, claims = report
    with open_page((folder / "index.html").as_uri(), settle_ms=300) as (page, messages, failed):
        images = page.evaluate(IMAGES)
        links = page.evaluate(REPLAY_LINKS)
        sections = page.evaluate("() => document.querySelectorAll('section').length")
    assert not errors(messages), errors(messages)
    assert not failed, failed
    assert images and all(ok for _, ok in images), [src for src, ok in images if not ok]
    assert sections == len(claims)
    assert len(links) == 5 and all((folder / href).is_file() for href in links)


def test_every_claim_has_a_verdict_and_numbers(report):
    folder, claims = report
    stored = json.loads((folder / "claims.json").read_text())
    assert len(stored) == len(claims) >= 10
    for claim in stored:
        assert claim["verdict"] in ("reproduced", "differs", "new")
        assert claim["numbers"], claim["claim"]


def test_rerun_resumes_from_stored_experiments(report):
    folder, claims = report
    said = []
    again = reproduce(output=folder, preset="quick", workers=2, log=said.append)
    assert [c.verdict for c in again] == [c.verdict for c in claims]
    assert not any("running" in line for line in said), said
