"""Certificates that leave certroa: `certroa export REGION --format json|python|casadi` and `load_export`.

    write_export(region, "cert.json", "json", system=system)    # the set, its claim, fingerprint, proof record
    region = load_export("cert.json")                            # kind "reference" until `certroa recheck`

`evaluator.py` imports only numpy: it is copied next to every JSON export (and embedded in Python exports), so a
peer evaluates the set without certroa.  The format is `docs/export.schema.json` (schema `certroa.export/1`); one
exporter per region type (`exporters.EXPORTERS`), one rule per type in the evaluator (`evaluator.CONTAINS`).
"""

from certroa.export.document import SCHEMA, export_document
from certroa.export.exporters import EXPORTERS, exporter, region_node
from certroa.export.formats import FORMATS, write_export
from certroa.export.importer import IMPORTERS, ExportedRegion, load_export, native_region

__all__ = ["SCHEMA", "export_document", "EXPORTERS", "exporter", "region_node", "FORMATS", "write_export",
           "IMPORTERS", "ExportedRegion", "load_export", "native_region"]
