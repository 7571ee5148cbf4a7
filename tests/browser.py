"""A real headless browser (Debian's chromium, driven by playwright)."""

import contextlib
import shutil

CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",  # software WebGL for Meshcat, headless
]


@contextlib.contextmanager
def open_page(url, *, settle_ms=1500):
    """Yields (page, console messages [(type, text)], failed requests)."""
    from playwright.sync_api import sync_playwright

    executable = shutil.which("chromium")
    assert executable, "Debian's chromium is needed: make test installs it (make chromium)"
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=executable, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page()
            messages, failed = [], []
            page.on("console", lambda m: messages.append((m.type, m.text)))
            page.on("pageerror", lambda e: messages.append(("error", str(e))))
            page.on("requestfailed", lambda r: failed.append(r.url))
            page.goto(url)
            page.wait_for_load_state("load")
            page.wait_for_timeout(settle_ms)
            yield page, messages, failed
        finally:
            browser.close()


def errors(messages):
    return [text for kind, text in messages if kind == "error"]
