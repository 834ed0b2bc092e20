"""The controller for a real-time target: generated C, its self-test, software in the loop."""

from __future__ import annotations

from .._lazy import lazy_exports

__getattr__, __dir__ = lazy_exports(__name__, {
    "export_c": ".c_export",
    "ExportError": ".c_export",
    "CompiledController": ".c_build",
    "CompileError": ".c_build",
    "find_compiler": ".c_build",
    "generate_controller": ".c_controller",
    "design_learning": ".c_learning",
    "runner_files": ".c_runner",
    "run_sil": ".sil",
    "run_scenario_sil": ".sil",
    "SilRun": ".sil",
})
