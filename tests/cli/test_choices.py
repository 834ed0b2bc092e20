"""The command line's choice lists are the library's (they are repeated where the library's
module is too heavy to import for ``--help``)."""

from __future__ import annotations

from piezoscan import hysteresis
from piezoscan.cli import choices, scan
from piezoscan.control.registry import CONTROLLER_NAMES
from piezoscan.identify import excitation, excitation_kinds
from piezoscan.io import scenario
from piezoscan.scan import scanner


def test_delta_forms_and_output_formats_equal_the_library_lists():
    assert choices.DELTA_FORMS == hysteresis.DELTA_FORMS
    assert choices.OUTPUT_FORMATS == scenario.OUTPUT_FORMATS


def test_excitation_kinds_are_the_generators_kinds():
    assert excitation.KINDS is excitation_kinds.KINDS
    assert excitation.DEFAULTS is excitation_kinds.DEFAULTS


def test_scan_command_offers_every_controller_of_the_scan_rig():
    assert scan.CONTROLLER_NAMES is CONTROLLER_NAMES
    assert set(CONTROLLER_NAMES) == set(scanner.CONTROLLERS)
