"""The base layer: errors, registries, parameter dataclasses, file formats, plugins, compiled
code, numerics.
"""
