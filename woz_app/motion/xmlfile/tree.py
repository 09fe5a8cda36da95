"""A small, line-numbered element tree read with defusedxml.

The behaviour loader needs the line of every element for its error messages, which
``defusedxml.ElementTree`` does not keep.  This module reads a document through defusedxml's
SAX driver (DTDs, entity declarations and external references are all refused) into
:class:`XmlElement` nodes that remember their line.

Hostile documents are refused while they are read, before the tree grows: a document larger
than ``max_text_mb``, elements nested deeper than ``max_xml_depth`` or more than
``max_xml_elements`` elements raise :class:`~woz_app.motion.errors.BehaviourLimitError` at the
line where the limit is crossed.  Reading is iterative (expat), so no depth is too deep to
report.
"""

from __future__ import annotations

import io
import xml.sax
import xml.sax.handler
import xml.sax.xmlreader
from dataclasses import dataclass, field

import defusedxml.common
import defusedxml.sax

from woz_app.limits import Limits, current_limits
from woz_app.motion.errors import BehaviourError, BehaviourLimitError
from woz_app.motion.xmlfile.values import shown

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
    def __init__(self, file: str | None, limits: Limits) -> None:
        super().__init__()
        self.file = file
        self.limits = limits
        self.count = 0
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
        self.count += 1
        if len(self.stack) >= self.limits.max_xml_depth:
            raise self.limit(
                name, f"elements nest deeper than {self.limits.max_xml_depth}", "max_xml_depth"
            )
        if self.count > self.limits.max_xml_elements:
            raise self.limit(
                name, f"more than {self.limits.max_xml_elements} elements", "max_xml_elements"
            )
        element = XmlElement(name, {k: attrs[k] for k in attrs.getNames()}, [], self.line() or 0)
        if self.stack:
            self.stack[-1].children.append(element)
        else:
            self.root = element
        self.stack.append(element)

    def endElement(self, name: str) -> None:
        del name
        self.stack.pop()

    def limit(self, tag: str, what: str, name: str) -> BehaviourLimitError:
        return BehaviourLimitError(
            self.limits.exceeded_message(what, name),
            file=self.file,
            line=self.line(),
            element=tag,
        )

    def characters(self, content: str) -> None:
        if content.strip() and self.stack:
            top = self.stack[-1]
            raise BehaviourError(
                "unexpected text inside the element: elements take their parameters as attributes",
                file=self.file,
                line=self.line(),
                element=top.tag,
            )


def parse_xml(
    text: str | bytes, file: str | None = None, *, limits: Limits | None = None
) -> XmlElement:
    """Parse ``text`` into an :class:`XmlElement` tree.

    Parameters
    ----------
    text
        The document (``str`` is encoded as UTF-8).
    file
        The file name used in error messages.
    limits
        The limits to apply (default: :func:`~woz_app.limits.current_limits`).

    Raises
    ------
    BehaviourError
        For malformed XML, a DTD, entity declarations or external references, and text content
        inside elements; the message names the file and line and never quotes the text.
    BehaviourLimitError
        Larger than ``max_text_mb``, deeper than ``max_xml_depth`` or more elements than
        ``max_xml_elements``.
    """
    lim = limits if limits is not None else current_limits()
    data = text.encode("utf-8") if isinstance(text, str) else text
    if len(data) > lim.bytes_limit("max_text_mb"):
        raise BehaviourLimitError(
            f"the document has {len(data) / (1024 * 1024):.1f} MiB, more than the limit "
            f"max_text_mb={lim.max_text_mb}; " + Limits.how_to_raise("max_text_mb"),
            file=file,
        )
    handler = _Builder(file, lim)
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
            f"entity declarations are not allowed (entity {shown(exc.name)})",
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
