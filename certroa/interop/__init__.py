"""Optional bridges to other tools (`certroa.interop.andes`: the ANDES power-system simulator).

Nothing here is imported by `import certroa`; each bridge imports its tool lazily, inside the functions
that need it, and raises `certroa.errors.DependencyError` (naming the extra to install) when it is missing.
"""
