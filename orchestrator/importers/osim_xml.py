"""OpenSim 4 XML (.osim, external loads) as read by kneecosim's importers: the parsed tree,
the line each element starts on, and errors that name the file, the line and the element
(``model.osim line 212: <CustomJoint name="knee_r">: no socket_parent_frame``)."""
from __future__ import annotations

import posixpath
import xml.etree.ElementTree as ET
from pathlib import Path
from xml.parsers import expat

from units.errors import InputError

__all__ = ["OsimError", "XmlDocument", "socket_path"]


class OsimError(InputError):
    """An OpenSim file an importer cannot read: the message names file, line and element."""


def socket_path(ref: str, owner: str) -> str:
    """The absolute component path of socket path ``ref`` of the component at ``owner``:
    OpenSim's are absolute ("/bodyset/femur_r") or relative to the socket's owner ("..",
    "femur_r_offset")."""
    joined = ref if ref.startswith("/") else posixpath.join(owner, ref)
    return "/" + posixpath.normpath(joined).lstrip("/")


class XmlDocument:
    """The parsed file, and the line each element starts on (expat's CurrentLineNumber;
    ElementTree's own parser does not keep it). Its errors are ``error_type``, so that each
    reader raises its own kind."""

    def __init__(self, path: Path, error_type: type[OsimError] = OsimError) -> None:
        self.path = path
        self.error_type = error_type
        self.lines: dict[ET.Element, int] = {}
        builder = ET.TreeBuilder()
        parser = expat.ParserCreate()
        parser.buffer_text = True

        def start(tag: str, attrs: dict[str, str]) -> None:
            self.lines[builder.start(tag, attrs)] = parser.CurrentLineNumber

        parser.StartElementHandler = start
        parser.EndElementHandler = builder.end
        parser.CharacterDataHandler = builder.data
        try:
            parser.Parse(path.read_bytes(), True)
        except OSError as exc:
            raise error_type(f"{path}: cannot read: {exc}") from exc
        except expat.ExpatError as exc:
            raise error_type(f"{path.name} line {exc.lineno}: not valid XML: "
                            f"{expat.ErrorString(exc.code)}") from None
        self.root = builder.close()

    def joint_sockets(self, el: ET.Element) -> tuple[str, str, str]:
        """A joint's component path and the socket paths of its parent and child frames."""
        parent = self.text(el, "socket_parent_frame")
        child = self.text(el, "socket_child_frame")
        if parent is None or child is None:
            raise self.error(el, "no socket_parent_frame / socket_child_frame")
        return f"/jointset/{el.get('name')}", parent, child

    def where(self, el: ET.Element) -> str:
        name = el.get("name")
        label = f"<{el.tag} name=\"{name}\">" if name else f"<{el.tag}>"
        return f"{self.path.name} line {self.lines.get(el, '?')}: {label}"

    def error(self, el: ET.Element, message: str) -> OsimError:
        return self.error_type(f"{self.where(el)}: {message}")

    # -- values ------------------------------------------------------------------------
    def text(self, el: ET.Element, tag: str) -> str | None:
        child = el.find(tag)
        if child is None or child.text is None or not child.text.strip():
            return None
        return child.text.strip()

    def numbers(self, el: ET.Element, tag: str, n: int | None = None,
                default: tuple[float, ...] | None = None) -> tuple[float, ...]:
        text = self.text(el, tag)
        if text is None:
            if default is None:
                raise self.error(el, f"no <{tag}>")
            return default
        child = el.find(tag)
        try:
            values = tuple(float(t) for t in text.split())
        except ValueError:
            raise self.error(child, f"not numbers: {text!r}") from None
        if n is not None and len(values) != n:
            raise self.error(child, f"expected {n} numbers, got {len(values)}: {text!r}")
        return values

    def number(self, el: ET.Element, tag: str, default: float | None = None) -> float:
        return self.numbers(el, tag, 1, None if default is None else (default,))[0]

    def flag(self, el: ET.Element, tag: str, default: bool) -> bool:
        text = self.text(el, tag)
        if text is None:
            return default
        if text.lower() not in ("true", "false"):
            raise self.error(el.find(tag), f"expected true or false, got {text!r}")
        return text.lower() == "true"
