"""The generated ``.h``/``.c`` of one compile carry one pair id, so a mismatched pair fails
to build instead of silently mixing two compiles.

``fbdsl compile`` writes a controller's header and source with two renames.  A process
killed between them, or two compiles of the same controller into one directory (``--real
double`` and ``--real float`` at once), could leave a header of one compile next to the
source of another.  :func:`seal` puts ``#define <GUARD>_PAIR 0x<id>`` into the header (id:
a hash of both texts) and, in the source right after it includes the header, a
preprocessor check that stops the build with ``#error`` when the header's id differs.
"""

from __future__ import annotations

import hashlib
import re

_GUARD = re.compile(r"^#ifndef (\w+)\n#define \1\n", re.M)
_ENDIF = re.compile(r"^#endif[^\n]*\n?\Z", re.M)


def pair_id(header: str, source: str) -> str:
    """The id of a header/source pair: 12 hex digits of a hash of both texts."""
    h = hashlib.sha256(header.encode("utf-8") + b"\0" + source.encode("utf-8"))
    return h.hexdigest()[:12]


def seal(files: dict[str, str]) -> dict[str, str]:
    """``files`` (name -> text) with every ``X.h``/``X.c`` pair sealed (see module doc);
    other files, and pairs whose layout is not the generator's, are returned unchanged."""
    out = dict(files)
    for name, header in files.items():
        if not name.endswith(".h") or name[:-2] + ".c" not in files:
            continue
        source_name = name[:-2] + ".c"
        source = files[source_name]
        guard = _GUARD.search(header)
        include = f'#include "{name}"\n'
        end = _ENDIF.search(header)
        if guard is None or end is None or include not in source:
            continue
        macro = f"{guard.group(1)}_PAIR"
        ident = pair_id(header, source)
        out[name] = (header[:end.start()] + f"#define {macro} 0x{ident}\n\n" +
                     header[end.start():])
        check = (f"#if !defined({macro}) || {macro} != 0x{ident}\n"
                 f'#error "{name} and {source_name} are from different compiles: '
                 'regenerate both"\n#endif\n')
        at = source.index(include) + len(include)
        out[source_name] = source[:at] + check + source[at:]
    return out
