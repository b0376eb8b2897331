"""Which numbers of the docs' prose are figures, and which of those no test checks.

A figure typed in a page's prose (not in a code block, a generated block or a
table, which have their own rules in ``tests/test_docs.py``) is either

* inside a *checked phrase*: a phrase some test rebuilds from the code (the
  core's configuration, a constant, a computation, a generated block) and
  finds in the page, so that the page fails when the code changes;
* part of a *dated record*: a paragraph that says when (a YYYY-MM-DD date)
  and on which machine (its CPU and instruction set, or "machine not
  recorded") a run measured it, the record of that run and not a claim
  about today's code;
* in the changelog, whose entries are the record of each change as it was
  made (a later change adds an entry, it does not edit the old ones);
* or not a figure at all: a task or package version, a date or a year, an
  issue, a commit, a reference to the thesis's equations, tables, figures
  and chapters, an item's number in a list or a reference to one.

:func:`unchecked` lists the numbers that are none of these.
"""

import re
from pathlib import Path

#: The pages' typography, read as the phrases spell it (ASCII).
PLAIN = str.maketrans({"\u2013": "-", "\u2212": "-", "\u00d7": "x", "\u03c3": "sigma"})
FENCE = re.compile(r"^```([^\n`]*)\n(.*?)^```\s*$", re.S | re.M)
GENERATED = re.compile(r"<!-- ([\w-]+):begin.*?<!-- \1:end -->"
                       r"|<!-- ([\w-]+) begin -->.*?<!-- \2 end -->", re.S)  # fmt: skip
DATE = re.compile(r"\b20\d\d-\d\d-\d\d\b")
MACHINE = re.compile(r"(?:AMD EPYC|Xeon)[^.]*?(?:AVX2|AVX-512)|machine not\s+recorded")
#: A number: digits with their separators, a unit of percent, powers (10⁶, 2⁶⁴).
NUMBER = re.compile(r"(?<![\w#./-])\d[\d,.]*(?:[⁰¹²³⁴⁵⁶⁷⁸⁹⁻]+)?(?![\w])")
#: What a number is when it is not a figure, by its neighbourhood.
NOT_A_FIGURE = re.compile(
    r"\b20\d\d-\d\d-\d\d\b"  # a date
    r"|\((?:CSU Sacramento, )?2010[;)]"  # the thesis's year
    r"|\b[Ii]ssues? \d+|#\d+"  # an issue
    r"|\b(?:eqs?\.?|equations?|Table|Figure|[Ff]igures|[Cc]hapter|section|thesis|§) ?\d[\d.-]*"
    r"|\((?:\d)\)"  # a reference to an item of a numbered list
    r"|\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*\d)[0-9a-f]{7,40}\b"  # a commit
)


#: The pages whose prose is a record as a whole.
RECORDS = ("docs/changelog.md",)


def prose(text: str) -> str:
    """The prose of a page: without code, generated blocks, tables, code
    spans, link targets, HTML comments and list items' numbers, in one line."""
    text = GENERATED.sub(" ", text)
    text = FENCE.sub(" ", text)
    text = re.sub(r"<!--.*?-->", " ", text, flags=re.S)
    text = re.sub(r"`[^`]*`", " ", text)
    text = re.sub(r"\]\([^)]*\)", "]", text)
    text = re.sub(r"\{\w+\}", " ", text)  # MyST roles
    lines = [re.sub(r"^\s*\d+\.\s", " ", line) for line in text.splitlines()
             if not line.lstrip().startswith("|")]  # fmt: skip
    return "\n".join(lines).translate(PLAIN)


def paragraphs(text: str) -> list[str]:
    return [" ".join(p.split()) for p in re.split(r"\n\s*\n", prose(text)) if p.strip()]


def is_dated(paragraph: str) -> bool:
    return bool(DATE.search(paragraph) and MACHINE.search(paragraph))


def unchecked(page: Path, phrases: list[str]) -> list[str]:
    """The numbers of ``page``'s prose that are neither in one of ``phrases``
    (checked by a test), nor in a dated record, nor something else than a
    figure; each with its context."""
    phrases = [" ".join(p.translate(PLAIN).split()) for p in phrases]
    out = []
    for paragraph in paragraphs(page.read_text(encoding="utf-8")):
        if is_dated(paragraph):
            continue
        covered = [False] * len(paragraph)
        spans = [m.span() for p in phrases for m in re.finditer(re.escape(p), paragraph)]
        spans += [m.span() for m in NOT_A_FIGURE.finditer(paragraph)]
        for a, b in spans:
            covered[a:b] = [True] * (b - a)
        for m in NUMBER.finditer(paragraph):
            if not covered[m.start()]:
                out.append(
                    f"{m.group()!r} in ...{paragraph[max(0, m.start() - 60) : m.end() + 30]}..."
                )
    return out
