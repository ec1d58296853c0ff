"""The learner's parameter classes: every field is declared once.

A dataclass field declared twice keeps only its last default, silently, so a parameter added under a name
already in use would change the other rule's value. This reads the source, not the classes."""

import ast
import inspect

from teachbot.learning import parameters


def _declared_twice(cls_node: ast.ClassDef) -> list[str]:
    seen: set[str] = set()
    twice: list[str] = []
    for node in cls_node.body:
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            name = node.target.id
            if name in seen:
                twice.append(name)
            seen.add(name)
    return twice


def test_no_parameter_is_declared_twice():
    tree = ast.parse(inspect.getsource(parameters))
    classes = [n for n in tree.body if isinstance(n, ast.ClassDef)]
    assert {c.name for c in classes} >= {"PhaseParameters", "SignalParameters", "LearningParameters"}
    assert {c.name: _declared_twice(c) for c in classes if _declared_twice(c)} == {}


def test_the_check_sees_a_field_declared_twice():
    tree = ast.parse("class P:\n    a: float = 1.0\n    b: int = 2\n    a: float = 3.0\n")
    assert _declared_twice(tree.body[0]) == ["a"]
