"""The layers of rclang, as imports: every arrow points down (docs/architecture.md).

Each module is listed with its layer, so a new module must enter this table in the commit that adds
it, and each layer lists the layers it may import.
"""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "rclang"

ALLOWED = {
    "kinematics": set(),
    "controller": {"kinematics"},
    "calibration": {"kinematics"},
    "params": {"kinematics"},
    "sim": {"kinematics", "controller"},
    "lang": {"kinematics", "controller"},
    "api": {"kinematics", "controller", "calibration", "params", "sim", "lang"},
    "repl": {"kinematics", "controller", "calibration", "params", "sim", "lang", "api"},
    "cli": {"kinematics", "controller", "calibration", "params", "sim", "lang", "api", "repl"},
    # the package's top also re-exports the error types where they are defined (lang, controller)
    "top": {"api", "cli", "controller", "lang"},
}

MODULES = {
    "__init__.py": "top",
    "__main__.py": "top",
    "kinematics/__init__.py": "kinematics",
    "kinematics/transforms.py": "kinematics",
    "kinematics/model.py": "kinematics",
    "kinematics/fk.py": "kinematics",
    "kinematics/puma.py": "kinematics",
    "kinematics/calibrated.py": "kinematics",
    "kinematics/config.py": "kinematics",
    "kinematics/ik.py": "kinematics",
    "kinematics/precise.py": "kinematics",
    "controller/__init__.py": "controller",
    "controller/errors.py": "controller",
    "controller/protocol.py": "controller",
    "calibration/__init__.py": "calibration",
    "calibration/identify.py": "calibration",
    "calibration/synthetic.py": "calibration",
    "calibration/measurements.py": "calibration",
    "calibration/validate.py": "calibration",
    "calibration/design.py": "calibration",
    "calibration/probe.py": "calibration",
    "calibration/files.py": "calibration",
    "params/__init__.py": "params",
    "params/codec.py": "params",
    "params/store.py": "params",
    "sim/__init__.py": "sim",
    "sim/truth.py": "sim",
    "sim/plate.py": "sim",
    "sim/contact.py": "sim",
    "sim/seating.py": "sim",
    "sim/cell.py": "sim",
    "lang/__init__.py": "lang",
    "lang/grammar.py": "lang",
    "lang/source.py": "lang",
    "lang/errors.py": "lang",
    "lang/ast.py": "lang",
    "lang/parser.py": "lang",
    "lang/values.py": "lang",
    "lang/library.py": "lang",
    "lang/host.py": "lang",
    "lang/scope.py": "lang",
    "lang/interpreter.py": "lang",
    "lang/runtime.py": "lang",
    "lang/evaluate.py": "lang",
    "lang/motions.py": "lang",
    "lang/nesting.py": "lang",
    "lang/check.py": "lang",
    "lang/check_types.py": "lang",
    "lang/check_motion.py": "lang",
    "lang/check_passes.py": "lang",
    "lang/check_calls.py": "lang",
    "lang/check_try.py": "lang",
    "lang/lexer.py": "lang",
    "controller/profile.py": "controller",
    "controller/planner/__init__.py": "controller",
    "controller/planner/state.py": "controller",
    "controller/planner/results.py": "controller",
    "controller/planner/checks.py": "controller",
    "controller/planner/sampling.py": "controller",
    "controller/planner/joint.py": "controller",
    "controller/planner/blending.py": "controller",
    "controller/planner/solving.py": "controller",
    "controller/planner/moving.py": "controller",
    "controller/planner/poses.py": "controller",
    "repl/__init__.py": "repl",
    "repl/protocol.py": "repl",
    "repl/describe.py": "repl",
    "repl/complete.py": "repl",
    "repl/prompt.py": "repl",
    "repl/jobs.py": "repl",
    "repl/helpers.py": "repl",
    "repl/app.py": "repl",
    "repl/lookup.py": "repl",
    "repl/start.py": "repl",
    "cli/__init__.py": "cli",
    "cli/main.py": "cli",
    "cli/demo.py": "cli",
    "cli/examples_cmd.py": "cli",
    "cli/params_cmd.py": "cli",
    "cli/robot_args.py": "cli",
    "cli/repl_cmd.py": "cli",
    "cli/common.py": "cli",
    "cli/run_cmd.py": "cli",
    "cli/check_cmd.py": "cli",
    "api/__init__.py": "api",
    "api/host.py": "api",
    "api/calibrations.py": "api",
    "api/planning.py": "api",
    "api/running.py": "api",
    "api/faults.py": "api",
    "api/samples.py": "api",
    "api/checks.py": "api",
    "api/session.py": "api",
    "api/arguments.py": "api",
    "cli/calibrate_cmd.py": "cli",
    "cli/calibrate_plot.py": "cli",
    "cli/run_plot.py": "cli",
    "api/probe_robot.py": "api",
    "api/calibrate.py": "api",
    "api/advice.py": "api",
    "api/progress.py": "api",
    "api/repeats.py": "api",
}


def _rclang_imports(path: Path) -> set[str]:
    """The rclang layers a module imports (absolute `rclang.x` or relative)."""
    return _imports_in(path.read_text(), path.relative_to(PACKAGE).parts)


def _imports_in(source: str, rel_parts: tuple[str, ...]) -> set[str]:
    tree = ast.parse(source)
    layers = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                if parts[0] == "rclang" and len(parts) > 1:
                    layers.add(parts[1])
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                parts = (node.module or "").split(".")
                if parts[0] == "rclang":
                    if len(parts) > 1:
                        layers.add(parts[1])
                    else:
                        layers.update(alias.name for alias in node.names)
            else:
                base = list(rel_parts[:-1])
                up = node.level - 1
                base = base[: len(base) - up] if up else base
                target = base + (node.module.split(".") if node.module else [])
                if target:
                    layers.add(target[0])
                else:
                    layers.update(alias.name for alias in node.names)
    return layers


def _layer_of(path: Path) -> str:
    return MODULES[path.relative_to(PACKAGE).as_posix()]


def test_every_module_is_in_the_layer_table():
    found = {p.relative_to(PACKAGE).as_posix() for p in PACKAGE.rglob("*.py")}
    assert found - MODULES.keys() == set(), "add new modules to MODULES with their layer"
    assert MODULES.keys() - found == set(), "remove deleted modules from MODULES"


def test_imports_point_down_only():
    violations = []
    for path in sorted(PACKAGE.rglob("*.py")):
        layer = _layer_of(path)
        for imported in _rclang_imports(path):
            if imported in ("__version__",):
                continue
            if imported != layer and imported not in ALLOWED[layer]:
                violations.append(f"{path.relative_to(PACKAGE)} ({layer}) imports {imported}")
    assert violations == []


def test_the_checker_sees_upward_imports_of_every_form():
    """The checker must catch a violation, or the test above proves nothing."""
    source = "from ..lang import parser\nimport rclang.sim\nfrom rclang import params\n"
    assert _imports_in(source, ("kinematics", "fk.py")) == {"lang", "sim", "params"}
    assert _imports_in("from . import model\n", ("kinematics", "fk.py")) == {"kinematics"}
