"""The built leaderboard page in a real browser (headless Debian Chromium).

Renders ``site/index.html`` of a temporary leaderboard, checks the rows, sorts
by clicking headers (DevTools ``Runtime.evaluate``), checks the ``?sort=`` hook
with ``--dump-dom``, that injected markup stays inert, that a detail view
opens, and saves a screenshot (to ``$GDGR_ARTIFACT_DIR`` when set).
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

import pytest

from gdgr_bench.leaderboard.builder import build
from gdgr_bench.leaderboard.store import Store

sys.path.insert(0, str(Path(__file__).parent / "data" / "leaderboard"))
import lb_browser as browser  # noqa: E402
import lb_corpus as corpus  # noqa: E402

pytestmark = pytest.mark.skipif(
    not browser.available(),
    reason="/usr/bin/chromium is missing (apt-get install -y chromium chromium-driver)",
)

TINY = "gdgr/minigrid-tiny-v0"
ROWS = (
    "Array.from(document.querySelectorAll('table.board tbody tr')).map(r => r.dataset.recognizer)"
)


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> dict:
    tmp = tmp_path_factory.mktemp("site")
    store = Store(tmp / "leaderboard")
    entries = [
        ("uniform", 0.45, {}, 0),
        ("proximity", 0.6, {}, 0),
        ("oracle", 0.97, {"privileged": True}, 0),
        ("graql", 0.8, {"adapt_steps": 20000, "adapt_seconds": 4.0}, 20000),
        ("gc-aura", 0.7, {"adapt_steps": 300, "adapt_seconds": 1.0}, 300),
    ]
    for i, (name, skill, kwargs, _) in enumerate(entries):
        doc = corpus.make_results(name, skill, suite_id=TINY, rng_seed=i, **kwargs)
        if name == "gc-aura":  # free-text provenance that tries to inject markup
            doc["hardware"]["cpu_model"] = '<img src=x onerror="window.__pwned=1">'
            doc["recognizer"]["config"] = {"note": "<script>window.__pwned=2</script>"}
        store.submit(corpus.write(tmp / f"{name}.json", doc))
    result = build(store)
    (board,) = result.boards
    return {
        "page": store.root / "site" / "index.html",
        "board": board,
        "steps": {name: steps for name, _, _, steps in entries},
        "tmp": tmp,
    }


def test_page_renders_sorts_and_screenshots(site):
    board = site["board"]
    url = site["page"].resolve().as_uri()
    artifacts = Path(os.environ.get("GDGR_ARTIFACT_DIR", site["tmp"]))
    with browser.Browser(site["tmp"] / "profile", width=1280, height=1000) as b:
        b.open(url)
        # the right rows, in rank order, ceiling first and unranked
        built_order = [r.provenance.recognizer for r in board.rows]
        assert b.eval(ROWS) == built_order
        assert built_order[0] == "oracle"
        assert b.eval("document.querySelector('tr.ceiling td').textContent") == "–"
        assert b.eval("document.querySelectorAll('tr.floor').length") == 2
        assert b.eval("document.querySelectorAll('svg g.pt circle, svg g.pt path').length") == 5
        # injected markup is inert text
        assert b.eval("window.__pwned === undefined")
        assert b.eval("document.querySelectorAll('img').length") == 0
        # clicking a header sorts: adaptation env steps, ascending first
        b.eval("document.querySelector('th[data-col=env_steps]').click()")
        order = b.eval(ROWS)
        steps = [site["steps"][n] for n in order]
        assert steps == sorted(steps) and order[-1] == "graql"
        b.eval("document.querySelector('th[data-col=env_steps]').click()")
        assert b.eval(ROWS)[0] == "graql"
        sort_state = "document.querySelector('th[data-col=env_steps]').getAttribute('aria-sort')"
        assert b.eval(sort_state) == "descending"
        # back to the score, descending: the built order again
        b.eval("document.querySelector('th[data-col=score]').click()")
        f1 = b.eval(
            "Array.from(document.querySelectorAll('table.board tbody tr'))"
            ".map(r => Number(r.cells[2].dataset.v))"
        )
        assert f1 == sorted(f1, reverse=True)
        shot = b.screenshot(artifacts / "leaderboard.png")
        assert shot.stat().st_size > 10_000
        # the detail view of a submission opens on its anchor
        name = next(r.name for r in board.rows if r.provenance.recognizer == "gc-aura")
        b.eval(f"document.querySelector('a[href=\"#d-{name}\"]').click()")
        assert b.eval(f"getComputedStyle(document.getElementById('d-{name}')).display") == "block"
        text = b.eval(f"document.getElementById('d-{name}').textContent")
        assert "<script>window.__pwned=2</script>" in text and "Package version" in text
        b.screenshot(artifacts / "leaderboard-detail.png")
        assert b.eval("window.__pwned === undefined")
    print(f"screenshot: {shot}")


def test_sort_hook_via_dump_dom(site):
    url = site["page"].resolve().as_uri() + "?sort=recognizer&dir=asc"
    dom = browser.dump_dom(url, site["tmp"] / "profile-dump")
    body = dom.split("<tbody>", 1)[1].split("</tbody>", 1)[0]
    order = re.findall(r'data-recognizer="([^"]+)"', body)
    assert order == sorted(r.provenance.recognizer for r in site["board"].rows)
    assert 'aria-sort="ascending"' in dom
