"""Campaigns: the YAML schema, include files, vehicles, sweeps, job lists, jobs, trace policy,
starter files.
"""
