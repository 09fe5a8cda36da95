"""A small, line-numbered element tree read with defusedxml.

The behaviour loader needs the line of every element for its error messages, which
``defusedxml.ElementTree`` does not keep.  This module reads a document through defusedxml's
SAX driver (DTDs, entity declarations and external references are all refused) into
:class:`XmlElement` nodes that remember their line.
"""

from __future__ import annotations

import io
import xml.sax
import xml.sax.handler
import xml.sax.xmlreader
from dataclasses import dataclass, field

import defusedxml.common
import defusedxml.sax

from woz_app.motion.errors import BehaviourError

__all__ = ["XmlElement", "parse_xml"]


@dataclass(eq=False)
class XmlElement:
    """One element of a parsed document.

    Attributes
    ----------
    tag
        The element name.
    attrs
        Attribute name → raw text, in document order.
    children
        Child elements in document order (text, comments and processing instructions dropped).
    line
        1-based line of the start tag.
    """

    tag: str
    attrs: dict[str, str] = field(default_factory=dict)
    children: list[XmlElement] = field(default_factory=list)
    line: int = 0


class _Builder(xml.sax.handler.ContentHandler):
    def __init__(self, file: str | None) -> None:
        super().__init__()
        self.file = file
        self.root: XmlElement | None = None
        self.stack: list[XmlElement] = []
        self.locator: xml.sax.xmlreader.Locator | None = None

    def setDocumentLocator(self, locator: xml.sax.xmlreader.Locator) -> None:
        self.locator = locator

    def line(self) -> int | None:
        if self.locator is None:
            return None
        line = self.locator.getLineNumber()
        return int(line) if line is not None else None

    def startElement(self, name: str, attrs: xml.sax.xmlreader.AttributesImpl) -> None:
        element = XmlElement(name, {k: attrs[k] for k in attrs.getNames()}, [], self.line() or 0)
        if self.stack:
            self.stack[-1].children.append(element)
        else:
            self.root = element
        self.stack.append(element)

    def endElement(self, name: str) -> None:
        del name
        self.stack.pop()

    def characters(self, content: str) -> None:
        if content.strip() and self.stack:
            top = self.stack[-1]
            raise BehaviourError(
                f"unexpected text {content.strip()[:30]!r}: elements take their parameters as "
                "attributes",
                file=self.file,
                line=self.line(),
                element=top.tag,
            )


def parse_xml(text: str | bytes, file: str | None = None) -> XmlElement:
    """Parse ``text`` into an :class:`XmlElement` tree.

    Parameters
    ----------
    text
        The document (``str`` is encoded as UTF-8).
    file
        The file name used in error messages.

    Raises
    ------
    BehaviourError
        For malformed XML, a DTD, entity declarations or external references, and text content
        inside elements; the message names the file and line.
    """
    data = text.encode("utf-8") if isinstance(text, str) else text
    handler = _Builder(file)
    parser = defusedxml.sax.make_parser()
    parser.forbid_dtd = True
    parser.forbid_entities = True
    parser.forbid_external = True
    parser.setContentHandler(handler)
    source = xml.sax.xmlreader.InputSource()
    source.setByteStream(io.BytesIO(data))
    try:
        parser.parse(source)
    except xml.sax.SAXParseException as exc:
        raise BehaviourError(
            f"not well-formed XML: {exc.getMessage()}", file=file, line=exc.getLineNumber()
        ) from None
    except defusedxml.common.DTDForbidden:
        raise BehaviourError(
            "a DOCTYPE/DTD is not allowed in behaviour files", file=file, line=handler.line()
        ) from None
    except defusedxml.common.EntitiesForbidden as exc:
        raise BehaviourError(
            f"entity declarations are not allowed (entity '{exc.name}')",
            file=file,
            line=handler.line(),
        ) from None
    except defusedxml.common.ExternalReferenceForbidden:
        raise BehaviourError(
            "external references are not allowed", file=file, line=handler.line()
        ) from None
    if handler.root is None:
        raise BehaviourError("the document is empty", file=file)
    return handler.root
