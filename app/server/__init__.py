"""The page's plumbing: a page as a target, the page script, the message window, memory, and
Chromium for the tests."""
