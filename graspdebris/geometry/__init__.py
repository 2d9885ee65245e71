"""Debris geometry: mesh loading and checks, mass properties, sampling, clearance tests."""

from .debris import Debris, load_debris, load_mesh, project_contacts

__all__ = ["Debris", "load_debris", "load_mesh", "project_contacts"]
