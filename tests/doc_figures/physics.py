"""The checked phrases of ... (see ``tests/doc_figures/__init__.py``)."""


def phrases() -> list[tuple[str, str]]:
    """(page, phrase) for each figure of these pages' prose, rebuilt from the code."""
    return []
