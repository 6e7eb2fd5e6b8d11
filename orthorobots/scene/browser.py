"""Opening a page in the user's graphical browser, never a console one, never raising."""

from __future__ import annotations

import webbrowser

__all__ = ["open_browser"]


def open_browser(url: str) -> bool:
    """Open ``url`` in a new tab of a graphical browser if there is one; True when a browser was asked.

    Console browsers (lynx, w3m...), which would take over the terminal until they exit, are not used; having no
    browser, or one that fails, is not an error.
    """
    try:
        browser = webbrowser.get()
        if isinstance(browser, webbrowser.GenericBrowser) and not isinstance(browser, webbrowser.BackgroundBrowser):
            return False
        return bool(browser.open(url, new=2))
    except Exception:
        return False
