"""The learner registry maps each `--learner` name to its learner, and the agents package has
no import cycle: the interface imports no learner, and neither learner imports the other."""

import ast
import pathlib

import pytest

from agents.learner import Learner
from agents.registry import LEARNERS, make_learner
from tasks.common.goals import GoalSpec, position_goal_fns

AGENTS = pathlib.Path(__file__).resolve().parents[2] / "agents"


def _spec() -> GoalSpec:
    reward_fn, success_fn = position_goal_fns(0.05, "sparse")
    return GoalSpec(10, 3, 4, 50, reward_fn, success_fn)


@pytest.mark.parametrize("name", sorted(LEARNERS))
def test_each_name_makes_its_learner(name):
    from agents.config import AgentConfig

    learner = make_learner(name, AgentConfig(hidden_sizes=(8,)), _spec())
    assert isinstance(learner, Learner) and learner.name == name
    assert learner.policy_fields and "actor_params" in learner.policy_fields


def test_an_unknown_learner_is_one_error_naming_the_known_ones():
    with pytest.raises(ValueError, match="unknown learner 'td3'; known: ddpg, sac"):
        make_learner("td3", None, _spec())


def _imports() -> dict[str, set[str]]:
    """Each module of `agents` -> the modules of `agents` it imports (anywhere in it)."""
    graph = {}
    for path in AGENTS.rglob("*.py"):
        parts = path.relative_to(AGENTS.parent).with_suffix("").parts
        module = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if (
                isinstance(node, ast.ImportFrom)
                and node.module
                and node.module.startswith("agents")
            ):
                found.add(node.module)
                found.update(f"{node.module}.{alias.name}" for alias in node.names)
            elif isinstance(node, ast.Import):
                found.update(a.name for a in node.names if a.name.startswith("agents"))
        graph[module] = found
    return {module: {m for m in found if m in graph} - {module} for module, found in graph.items()}


def test_the_agents_package_has_no_import_cycle():
    graph = _imports()
    state = {}

    def visit(module, path):
        if state.get(module) == "done":
            return
        assert state.get(module) != "open", "import cycle: " + " -> ".join([*path, module])
        state[module] = "open"
        for other in graph[module]:
            visit(other, [*path, module])
        state[module] = "done"

    for module in graph:
        visit(module, [])
    learners = ("agents.ddpg_her", "agents.sac_her")
    assert not {m for m in graph["agents.learner"] if m.startswith(learners)}
    assert not {m for m in graph["agents.ddpg_her.learning"] if m.startswith("agents.sac_her")}
    assert not {m for m in graph["agents.sac_her.learning"] if m.startswith("agents.ddpg_her")}
