"""The offline way to run a plan on a Create 1: compile it into an OI script (at most 100 bytes), check
it on a firmware model, and upload and verify it over the serial port.

``compiler`` turns a plan file into a script; ``upload`` stores, verifies and plays it.
"""
