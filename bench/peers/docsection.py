"""Replaces a marked section of a Markdown file (<!-- NAME:begin --> ... <!-- NAME:end -->),
or appends it, writing through a temporary file so a failure leaves the old file intact."""
import os
import pathlib
import re
import tempfile


def write_section(doc: pathlib.Path, name: str, body: str) -> None:
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    section = f"{begin}\n{body}\n{end}"
    text = doc.read_text()
    if begin in text:
        text = re.sub(re.escape(begin) + r".*?" + re.escape(end), lambda _: section, text, flags=re.S)
    else:
        text = text.rstrip("\n") + "\n\n" + section + "\n"
    fd, tmp = tempfile.mkstemp(dir=doc.parent, prefix=f".{doc.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, doc)
    except BaseException:
        os.unlink(tmp)
        raise
