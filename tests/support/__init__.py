"""Helpers shared by the test folders: simulator access, random missions and roadmap worlds."""
