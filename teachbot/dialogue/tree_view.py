"""Drawing a task structure as a rich Tree ("show me the task structure")."""

from __future__ import annotations

from rich.tree import Tree

from teachbot.knowledge.base import NodeRecord


def _label(node: NodeRecord) -> str:
    name = node.name or "[dim](not named yet)[/dim]"
    if node.child_count == 0:
        hands = ", ".join(f"{a} gripper" for a in node.hand_actions or []) if node.hand_actions is not None else "?"
        return f"{name}  [cyan](primitive: {hands or 'no hand action'})[/cyan]"
    if node.child_count is None:
        return f"{name}  [dim](steps not told yet)[/dim]"
    return f"[bold]{name}[/bold]" + (f"  [dim]({node.relationship.replace('_', ' ')})[/dim]"
                                     if node.relationship != "sequential" else "")


def task_tree(root: NodeRecord) -> Tree:
    tree = Tree(_label(root))

    def add(branch: Tree, node: NodeRecord) -> None:
        for child in node.children:
            add(branch.add(_label(child)), child)

    add(tree, root)
    return tree
