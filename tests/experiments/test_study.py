"""The study engine on a toy study of tiny cells with two chains (a policy hand-off and a CVAE
hand-off): it runs end to end, keeps what later cells need, resumes from the kept hand-offs with
an empty runs/, refuses damaged hand-offs, and its report's intervals shrink with seeds."""

import dataclasses
import json
import pathlib
import shutil

import numpy as np
import pytest

from agents.cvae.config import CVAEConfig
from experiments import grid, io, keep, study, study_report
from experiments.studies import Cell, Comparison, Evaluation, Study
from tests.helpers import TINY_AGENT, tiny_config

GUIDED = dataclasses.replace(
    TINY_AGENT, cvae=CVAEConfig(enabled=True, hidden_sizes=(8,), kl_weight=0.05, kl_samples=2)
)


def _toy() -> Study:
    base = dataclasses.replace(tiny_config(pathlib.Path("unused")), epochs=2)
    guided = dataclasses.replace(base, agent=GUIDED)
    evaluation = Evaluation(file="standard_eval.json", episodes=2)
    return Study(
        name="toy",
        question="a toy study of four tiny cells",
        seeds=(0,),
        cells=(
            Cell(name="scratch/0", config=base, condition="scratch", stratum="0"),
            Cell(name="cvae/0", config=guided, condition="cvae", stratum="0"),
            Cell(
                name="policy/1",
                config=base,
                policy_from=("scratch/0",),
                condition="policy",
                stratum="1",
                evaluations=(evaluation,),
            ),
            Cell(
                name="cvae/1",
                config=guided,
                cvae_from=("cvae/0",),
                condition="cvae",
                stratum="1",
            ),
        ),
        comparisons=(Comparison(condition="cvae", baseline="scratch"),),
    )


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """The toy study run once, sequentially, with what it kept."""
    root = tmp_path_factory.mktemp("toy")
    where = study.Where(root / "runs", root / "results")
    toy = _toy()
    study.run(toy, (0,), where, grid.RayOptions())
    return toy, where


def _kept(where: study.Where, toy: Study, name: str) -> pathlib.Path:
    return where.kept_dir(toy, toy.cell(name), 0)


def test_a_study_runs_end_to_end_and_keeps_only_the_hand_offs_it_needs(finished):
    toy, where = finished
    for cell in toy.cells:
        kept = _kept(where, toy, cell.name)
        assert keep.unfinished(kept) is None and (kept / "config.json").exists()
    # scratch/0 hands its policy to policy/1, cvae/0 its CVAE to cvae/1; policy/1 is evaluated.
    assert set(json.loads((_kept(where, toy, "scratch/0") / study.HANDOFF).read_text())) == {
        study.POLICY
    }
    assert set(json.loads((_kept(where, toy, "cvae/0") / study.HANDOFF).read_text())) == {
        study.CVAE
    }
    assert not (_kept(where, toy, "cvae/1") / "checkpoints").exists()
    assert (
        json.loads((_kept(where, toy, "policy/1") / "standard_eval.json").read_text())["episodes"]
        == 2
    )
    # The trimmed policy holds the policy's fields only, and is small.
    payload = io.load_checkpoint(_kept(where, toy, "scratch/0") / study.POLICY)
    fields = {path.split(".")[1].split("[")[0] for path in payload["state"].paths}
    from agents.ddpg_her.learning import POLICY_FIELDS

    assert fields == set(POLICY_FIELDS)  # no optimiser state, no CVAE
    run_best = where.run_dir(toy, toy.cell("scratch/0"), 0) / study.POLICY
    assert (_kept(where, toy, "scratch/0") / study.POLICY).stat().st_size < run_best.stat().st_size
    # The kept CVAE holds the run's arrays and manifest unchanged, deflated.
    run_cvae = where.run_dir(toy, toy.cell("cvae/0"), 0) / study.CVAE
    kept_cvae = _kept(where, toy, "cvae/0") / study.CVAE
    with np.load(run_cvae) as saved, np.load(kept_cvae) as kept_arrays:
        assert saved.files == kept_arrays.files
        assert all(np.array_equal(saved[k], kept_arrays[k]) for k in saved.files)
    assert kept_cvae.stat().st_size < run_cvae.stat().st_size
    # The report states their size, per file and in all.
    total = (
        kept_cvae.stat().st_size + (_kept(where, toy, "scratch/0") / study.POLICY).stat().st_size
    ) / 1e6
    line = study_report.handoffs_text(toy, where)
    assert line.startswith(
        f"Kept hand-offs (what later cells of a chain start from): 2 files, {total:.1f} MB"
    )
    assert f"`{study.CVAE}` 1 x {kept_cvae.stat().st_size / 1e6:.2f} MB" in line
    text = study.plan_text(toy, study.plan(toy, (0,), where))
    assert text.splitlines()[-1] == "to train: 0, kept: 4, waiting: 0"


def test_a_fresh_clone_resumes_from_the_kept_hand_offs_and_trains_only_what_is_missing(
    finished, tmp_path
):
    toy, where = finished
    clone = study.Where(tmp_path / "runs", tmp_path / "results")
    shutil.copytree(where.results, clone.results)
    before = io.read_metrics(_kept(clone, toy, "cvae/1"))
    shutil.rmtree(_kept(clone, toy, "cvae/1"))
    shutil.rmtree(_kept(clone, toy, "policy/1"))
    steps = study.plan(toy, (0,), clone)
    assert [s.key for s in steps if s.action == "train"] == ["policy/1/seed_0", "cvae/1/seed_0"]
    assert study.plan_text(toy, steps).splitlines()[-1] == "to train: 2, kept: 2, waiting: 0"
    study.run(toy, (0,), clone, grid.RayOptions())
    # Only the missing cells trained, each from the kept hand-off of the cell it needs.
    assert sorted(p.parent.name for p in (clone.run_root / "toy" / "fetch_reach").glob("*/*")) == [
        "cvae",
        "policy",
    ]
    config = json.loads((_kept(clone, toy, "cvae/1") / "config.json").read_text())
    assert config["agent"]["cvae"]["init_from"] == [str(_kept(clone, toy, "cvae/0"))]
    config = json.loads((_kept(clone, toy, "policy/1") / "config.json").read_text())
    assert config["init_from"] == str(_kept(clone, toy, "scratch/0"))
    # Deterministic: the retrained cell reproduces the curve kept before.
    assert keep.differs(before, io.read_metrics(_kept(clone, toy, "cvae/1"))) is None
    assert study.plan_text(toy, study.plan(toy, (0,), clone)).endswith(
        "to train: 0, kept: 4, waiting: 0"
    )


def test_a_kept_cell_lacking_a_new_hand_off_keeps_it_from_its_finished_run_else_trains_again(
    finished, tmp_path
):
    toy, where = finished
    # A cell declared later that starts from cvae/0's policy, which its kept copy lacks.
    both = Cell(
        name="both/1",
        config=toy.cell("cvae/1").config,
        policy_from=("cvae/0",),
        cvae_from=("cvae/0",),
        condition="both",
        stratum="1",
    )
    later = dataclasses.replace(toy, cells=(*toy.cells, both))
    # Without runs/ (a fresh clone): cvae/0 trains again.
    bare = study.Where(tmp_path / "bare" / "runs", tmp_path / "bare" / "results")
    shutil.copytree(where.results, bare.results)
    steps = {s.key: s for s in study.plan(later, (0,), bare)}
    assert steps["cvae/0/seed_0"].action == "train"
    # With its finished run here: its policy is kept from that run, nothing trains again.
    clone = study.Where(tmp_path / "runs", tmp_path / "results")
    shutil.copytree(where.results, clone.results)
    shutil.copytree(where.run_root, clone.run_root)
    steps = {s.key: s for s in study.plan(later, (0,), clone)}
    assert steps["cvae/0/seed_0"].action == "keep"
    assert "finished run" in study.plan_text(later, list(steps.values()))
    kept = _kept(clone, toy, "cvae/0")
    run = clone.run_dir(toy, toy.cell("cvae/0"), 0)
    cvae_before, metrics_before = (kept / study.CVAE).read_bytes(), (run / "metrics.jsonl").stat()
    study.run(later, (0,), clone, grid.RayOptions())
    assert set(json.loads((kept / study.HANDOFF).read_text())) == {study.POLICY, study.CVAE}
    assert study.handoff_present(kept, (study.POLICY, study.CVAE))
    assert (kept / study.CVAE).read_bytes() == cvae_before  # what it held stays as it was
    assert (run / "metrics.jsonl").stat().st_mtime_ns == metrics_before.st_mtime_ns
    config = json.loads((_kept(clone, later, "both/1") / "config.json").read_text())
    assert config["init_from"] == str(kept)
    assert study.plan_text(later, study.plan(later, (0,), clone)).endswith(
        "to train: 0, kept: 5, waiting: 0"
    )
    # A finished run of another curve than the kept one is no source: trains again.
    other = study.Where(tmp_path / "other" / "runs", tmp_path / "other" / "results")
    shutil.copytree(where.results, other.results)
    shutil.copytree(where.run_root, other.run_root)
    metrics = other.run_dir(toy, toy.cell("cvae/0"), 0) / "metrics.jsonl"
    lines = metrics.read_text().splitlines()
    record = json.loads(lines[-1])
    record["eval/success_rate"] = 0.123
    metrics.write_text("\n".join([*lines[:-1], json.dumps(record)]) + "\n")
    assert {s.key: s for s in study.plan(later, (0,), other)}["cvae/0/seed_0"].action == "train"


@pytest.mark.parametrize("damage", ["missing", "corrupt"])
def test_a_missing_or_damaged_kept_hand_off_is_one_error_naming_it(finished, tmp_path, damage):
    toy, where = finished
    clone = study.Where(tmp_path / "runs", tmp_path / "results")
    shutil.copytree(where.results, clone.results)
    shutil.rmtree(_kept(clone, toy, "cvae/1"))
    cvae = _kept(clone, toy, "cvae/0") / study.CVAE
    if damage == "missing":
        cvae.unlink()
    else:
        cvae.write_bytes(cvae.read_bytes()[:-10] + bytes(10))
    snapshot = {p: p.read_bytes() for p in clone.results.rglob("*") if p.is_file()}
    with pytest.raises(
        study.HandoffError, match=f"{cvae}.*is {damage if damage == 'missing' else 'damaged'}"
    ):
        study.run(toy, (0,), clone, grid.RayOptions())
    assert {p: p.read_bytes() for p in clone.results.rglob("*") if p.is_file()} == snapshot
    assert not clone.run_root.exists()


def test_a_kept_cell_of_other_settings_is_named(finished, tmp_path):
    toy, where = finished
    clone = study.Where(tmp_path / "runs", tmp_path / "results")
    shutil.copytree(where.results, clone.results)
    changed = dataclasses.replace(
        toy,
        cells=tuple(
            dataclasses.replace(c, config=dataclasses.replace(c.config, eval_episodes=3))
            if c.name == "scratch/0"
            else c
            for c in toy.cells
        ),
    )
    with pytest.raises(study.StudyChanged, match="scratch/0.*eval_episodes 2 / 3"):
        study.plan(changed, (0,), clone)


def test_the_study_runs_on_ray_to_the_same_kept_files(finished, tmp_path):
    pytest.importorskip("ray")
    toy, where = finished
    # The policy chain: a cell, and one that starts from its kept hand-off.
    chain = tuple(c for c in toy.cells if c.name in ("scratch/0", "policy/1"))
    toy = dataclasses.replace(toy, cells=chain, comparisons=())
    on_ray = study.Where(tmp_path / "runs", tmp_path / "results")
    study.run(toy, (0,), on_ray, grid.RayOptions(ray=True, cpus_per_run=1))
    for cell in toy.cells:
        a = io.read_metrics(_kept(where, toy, cell.name))
        b = io.read_metrics(_kept(on_ray, toy, cell.name))
        assert keep.differs(a, b) is None, cell.name


def test_the_entry_point_lists_and_plans_the_registered_studies(capsys):
    from experiments import studies

    text = study.main(study.StudyConfig(list=True))
    lines = text.splitlines()
    assert [line.split(":")[0] for line in lines] == list(studies.names())
    assert "goal_transfer_fetch_pick_and_place" in studies.names()
    with pytest.raises(ValueError, match="did you mean 'goal_transfer_fetch_reach'"):
        study.main(study.StudyConfig(name="goal_transfer_fetch_rech", plan=True))


# --- the report's intervals ------------------------------------------------------------------


def _synthetic(
    root: pathlib.Path,
    seeds: int,
    difference: float,
    strata: int = 3,
    names=("x", "y"),
    study_name: str = "synthetic",
) -> tuple[Study, study.Where]:
    """Kept runs of two conditions (`names`) on `strata` strata whose mean success differs by
    `difference` plus seeded noise (no training)."""
    base = tiny_config(pathlib.Path("unused"))
    cells = tuple(
        Cell(name=f"{c}/{s}", config=base, condition=c, stratum=str(s))
        for c in names
        for s in range(strata)
    )
    synthetic = Study(
        name=study_name,
        question="a known difference",
        cells=cells,
        comparisons=(Comparison(condition=names[0], baseline=names[1]),),
    )
    where = study.Where(root / "runs", root / "results")
    generator = np.random.default_rng(0)
    for cell in cells:
        for seed in range(seeds):
            folder = where.kept_dir(synthetic, cell, seed)
            folder.mkdir(parents=True)
            config = {**json.loads(json.dumps(_plain(base))), "seed": seed}
            (folder / "config.json").write_text(json.dumps(config))
            level = 0.4 + (difference if cell.condition == names[0] else 0.0)
            values = np.clip(level + 0.15 * generator.standard_normal(base.epochs), 0, 1)
            records = [
                {"epoch": i, "env_steps": 100 * (i + 1), "wall_clock": 1.0, "eval/success_rate": v}
                for i, v in enumerate(values.tolist())
            ]
            (folder / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    return synthetic, where


def test_the_figure_names_each_condition_once_however_many_seeds_each_panel_has(tmp_path):
    import matplotlib.pyplot as plt

    names = tuple(f"c{i}" for i in range(12))
    synthetic, where = _synthetic(tmp_path, 3, 0.2, strata=2, names=names)
    shutil.rmtree(where.kept_dir(synthetic, synthetic.cell("c1/0"), 2))
    fig = study_report.curves_figure(synthetic, study_report.collect(synthetic, where))
    legend = fig.legends[0]
    texts = [t.get_text() for t in legend.get_texts()]
    assert texts == ["c0", "c1 (2-3 of 3 seeds)", *names[2:]]
    # Past ten conditions the colours repeat, dashed: no two entries look the same.
    looks = {(h.get_color(), h.get_linestyle()) for h in legend.legend_handles}
    assert len(looks) == len(names)
    plt.close(fig)


def test_a_one_panel_figure_holds_its_title_and_a_legend_of_long_names(tmp_path):
    import matplotlib.pyplot as plt

    names = tuple(f"condition_{i}_with_a_name_as_long_as_the_studies_give" for i in range(2))
    long_name = "a_study_name_as_long_as_the_longest_we_keep"
    synthetic, where = _synthetic(tmp_path, 3, 0.2, strata=1, names=names, study_name=long_name)
    fig = study_report.curves_figure(synthetic, study_report.collect(synthetic, where))
    renderer = fig.canvas.get_renderer()
    frame = fig.bbox
    texts = [fig.get_suptitle(), *(t.get_text() for t in fig.legends[0].get_texts())]
    assert texts[1:] == list(names) and synthetic.name in texts[0]
    for artist in (fig._suptitle, fig.legends[0]):
        box = artist.get_window_extent(renderer)
        assert (
            frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0 <= box.y1 <= frame.y1
        )
    # The legend sits below the panel, not over it.
    assert (
        fig.legends[0].get_window_extent(renderer).y1 <= fig.axes[0].get_window_extent(renderer).y0
    )
    plt.close(fig)


def test_the_transfer_table_sets_each_later_setting_against_its_chains_first(tmp_path):
    base = tiny_config(pathlib.Path("unused"))
    cells = (
        Cell(name="a/0", config=base, condition="a", stratum="0"),
        Cell(name="a/1", config=base, condition="a", stratum="1", policy_from=("a/0",)),
        Cell(name="b/1", config=base, condition="b", stratum="1", policy_from=("a/0",)),
    )
    chain = Study(name="chain", question="q", cells=cells, sections=("transfer",))
    where = study.Where(tmp_path / "runs", tmp_path / "results")
    # Steps to 0.5: a/0 at its last epoch (300 steps), a/1 at 200, b/1 at 100 except in seed
    # 2, which never gets there.
    reach = {"a/0": 2, "a/1": 1, "b/1": 0}
    for cell in cells:
        for seed in range(3):
            folder = where.kept_dir(chain, cell, seed)
            folder.mkdir(parents=True)
            config = {**json.loads(json.dumps(_plain(base))), "seed": seed}
            (folder / "config.json").write_text(json.dumps(config))
            at = None if (cell.name, seed) == ("b/1", 2) else reach[cell.name]
            records = [
                {
                    "epoch": i,
                    "env_steps": 100 * (i + 1),
                    "wall_clock": 1.0,
                    "eval/success_rate": 0.6 if at is not None and i >= at else 0.1,
                }
                for i in range(base.epochs)
            ]
            (folder / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    assert {c: cell.name for c, cell in study_report.first_setting_cells(chain).items()} == {
        "a": "a/0",
        "b": "a/0",
    }
    rows = study_report.transfer_table(chain, study_report.collect(chain, where)).splitlines()
    assert rows[2] == "| a | 3 | 0.67 [0.67, 0.67] (3) | 1 0.67 |"
    assert rows[3] == "| b | 3 | 0.33 [0.33, 0.33] (2); 1 by the first only | 1 0.33 |"
    assert "## Transfer within each condition" in study_report.render(chain, where, tmp_path)


def _plain(config):
    from experiments.config import to_dict

    return to_dict(config)


def test_the_interval_shrinks_as_seeds_are_added_and_finds_a_known_difference(tmp_path):
    widths = []
    for seeds in (3, 30):
        synthetic, where = _synthetic(tmp_path / str(seeds), seeds, difference=0.2)
        kept = study_report.collect(synthetic, where)
        row = study_report.compare(synthetic, synthetic.comparisons[0], kept)
        estimate, low, high = row["mean"]
        widths.append(high - low)
        assert low <= estimate <= high
    assert widths[1] < 0.75 * widths[0]
    assert low > 0.1 and study_report.verdict(low, high) == "higher"
    synthetic, where = _synthetic(tmp_path / "none", 30, difference=0.0)
    row = study_report.compare(
        synthetic, synthetic.comparisons[0], study_report.collect(synthetic, where)
    )
    assert study_report.verdict(*row["mean"][1:]) == "no difference"


def test_an_interval_that_excludes_zero_never_prints_a_bound_of_zero_and_float_noise_is_zero():
    # a tiny but real difference: two decimals would print [+0.00, +0.00] beside "higher"
    text = study_report._signed((0.0021, 0.0004, 0.0042))
    assert text == "+0.0021 [+0.0004, +0.0042]"
    assert study_report.verdict(0.0004, 0.0042) == "higher"
    assert study_report._signed((-0.013, -0.02, -0.004)) == "-0.013 [-0.020, -0.004]"
    # spanning zero, or clear of it at two decimals, keeps two
    assert study_report._signed((0.001, -0.004, 0.003)) == "+0.00 [-0.00, +0.00]"
    assert study_report._signed((0.09, 0.06, 0.11)) == "+0.09 [+0.06, +0.11]"
    # equal means whose float difference is 1e-17: no difference, printed as such
    assert study_report.verdict(6.9e-18, 0.0025) == "no difference"
    assert study_report._signed((0.0017, 6.9e-18, 0.0025)) == "+0.00 [+0.00, +0.00]"


def test_a_comparison_whose_arms_share_no_seed_is_left_out_of_the_report(tmp_path):
    """Both arms kept, but of other seeds (x of seed 1 only, y of seeds 0 and 2): no pair, so
    no row, and the page is still written."""
    synthetic, where = _synthetic(tmp_path, 3, difference=0.2, strata=1)
    for condition, seeds in (("x", (0, 2)), ("y", (1,))):
        for seed in seeds:
            shutil.rmtree(where.kept_dir(synthetic, synthetic.cell(f"{condition}/0"), seed))
    kept = study_report.collect(synthetic, where)
    assert study_report.compare(synthetic, synthetic.comparisons[0], kept) is None
    page = study_report.render(synthetic, where, tmp_path)
    assert "| x vs y |" not in page


def test_a_report_rebuild_is_byte_identical_keeps_the_discussion_and_reuses_its_bootstraps(
    tmp_path, monkeypatch, capsys
):
    from rliable import library

    synthetic, where = _synthetic(tmp_path, 3, difference=0.2)
    docs = tmp_path / "docs"
    first = study_report.write(synthetic, where, docs)
    cache = where.run_root / "synthetic" / "report_bootstraps.json"
    assert len(json.loads(cache.read_text())) == 3  # final, mean, P(better) of one comparison
    page = docs / "synthetic.md"
    page.write_text(page.read_text().replace("(none yet)", "Our reading: x is better."))
    image = (docs / "synthetic" / "curves.png").read_bytes()

    def no_bootstrap(*args, **kwargs):
        raise AssertionError("a bootstrap was computed again")

    # Unchanged runs: every estimate is read from the cache, and the page is the same.
    with monkeypatch.context() as patched:
        patched.setattr(library, "get_interval_estimates", no_bootstrap)
        second = study_report.write(synthetic, where, docs)
        # More resamples are other estimates: computed, not read.
        patched.setattr(study_report, "REPS", 300)
        with pytest.raises(AssertionError, match="computed again"):
            study_report.write(synthetic, where, docs)
    assert "Our reading: x is better." in second
    assert second == first.replace("(none yet)", "Our reading: x is better.")
    assert (docs / "synthetic" / "curves.png").read_bytes() == image
    # The discussion is read when the page is written, not before its tables are made: an edit
    # made while they are computed is kept.
    real_render = study_report.render

    def render_while_edited(*args):
        generated = real_render(*args)
        page.write_text(page.read_text().replace("x is better", "edited meanwhile"))
        return generated

    monkeypatch.setattr(study_report, "render", render_while_edited)
    assert "Our reading: edited meanwhile." in study_report.write(synthetic, where, docs)
    monkeypatch.setattr(study_report, "render", real_render)
    # A damaged cache is one line and an empty cache: the estimates are made again, the same.
    for damage in ('["a list"]', '{"key": [1, "x", 3]}'):
        cache.write_text(damage)
        assert study_report.Bootstraps(cache).entries == {}
        assert "not a bootstrap cache" in capsys.readouterr().out
    cache.write_text("{not json")
    again = study_report.write(synthetic, where, docs)
    assert again == first.replace("(none yet)", "Our reading: edited meanwhile.")
    assert capsys.readouterr().out.count("not a bootstrap cache") == 1
    assert len(json.loads(cache.read_text())) == 3


def test_an_optional_evaluation_is_made_where_its_hand_off_is_kept_and_never_retrains(
    finished, tmp_path
):
    from experiments.evaluation import evaluate_cvae

    toy, where = finished
    clone = study.Where(tmp_path / "runs", tmp_path / "results")
    shutil.copytree(where.results, clone.results)
    own = Evaluation(file="cvae_own.json", episodes=2, policy="cvae", required=False)
    cells = tuple(
        dataclasses.replace(c, evaluations=(*c.evaluations, own)) if c.condition == "cvae" else c
        for c in toy.cells
    )
    changed = dataclasses.replace(toy, cells=cells)
    steps = {s.key: s for s in study.plan(changed, (0,), clone)}
    # cvae/0 kept its CVAE (cvae/1 carries it): evaluated; cvae/1 kept none: left as it is.
    assert (steps["cvae/0/seed_0"].action, steps["cvae/0/seed_0"].why) == (
        "evaluate",
        "cvae_own.json",
    )
    assert steps["cvae/1/seed_0"].action == "kept"
    study.run(changed, (0,), clone, grid.RayOptions())
    kept = _kept(clone, changed, "cvae/0")
    record = json.loads((kept / "cvae_own.json").read_text())
    assert not (clone.run_root / "toy").exists()  # nothing trained
    assert not (_kept(clone, changed, "cvae/1") / "cvae_own.json").exists()
    # The kept CVAE alone acted, on the cell's seed's episodes.
    config = json.loads((kept / "config.json").read_text())
    direct = evaluate_cvae(config, kept / study.CVAE, 2, own.seed_offset)
    assert record == {"episodes": 2, "success_rate": direct}


def test_the_goal_relative_condition_is_a_chain_of_cvaes_that_see_only_their_parts():
    import tasks
    from agents.her.preprocessing import condition_size
    from experiments import studies

    reach = studies.get("goal_transfer_fetch_reach")
    chain = [c for c in reach.cells if c.condition == "cvae_relative"]
    assert [c.stratum for c in chain] == list(reach.strata)
    parts = chain[0].config.agent.cvae.condition_on
    assert "goal_minus_achieved" in parts and "grip_pos" not in parts
    assert all(c.config.agent.cvae.condition_on == parts for c in chain)
    assert [c.cvae_from for c in chain] == [(), *[(c.name,) for c in chain[:-1]]]
    assert {"cvae_own.json", "cvae_next.json"} <= {e.file for e in chain[0].evaluations}
    spec = tasks.load("fetch_reach").task.goal_spec
    assert condition_size(spec, parts) == 10  # the goal offset 3, gripper 2 + 2, grip velocity 3
    labels = {c.name for c in reach.comparisons}
    assert {"cvae_relative vs scratch", "cvae_relative vs cvae"} <= labels


def test_a_variant_is_its_own_chain_and_a_condition_names_its_whole_chain():
    from experiments import studies
    from experiments.studies._goal_transfer import Variant, goal_transfer_study

    reach = studies.get("goal_transfer_fetch_reach")
    explore = [c for c in reach.cells if c.condition == "cvae_explore"]
    relative = [c for c in reach.cells if c.condition == "cvae_relative"]
    assert len(explore) == len(reach.strata)
    assert all(c.config.agent.cvae.prior_eps == 0.3 for c in explore)
    assert all(c.config.agent.cvae.prior_eps == 0.0 for c in relative)
    assert explore[0].config.agent.cvae.condition_on == relative[0].config.agent.cvae.condition_on
    assert [c.cvae_from for c in explore] == [(), *[(c.name,) for c in explore[:-1]]]
    assert {"cvae_explore vs cvae_relative", "cvae_explore vs cvae"} <= {
        c.name for c in reach.comparisons
    }
    # `--cells cvae_explore`: that chain and nothing else (it needs no other condition's run).
    chosen = study.pairs(reach, (0,), only=("cvae_explore",))
    assert [cell.name for cell, _ in chosen] == [c.name for c in explore]
    with pytest.raises(ValueError, match="has no cell 'cvae_explor'"):
        study.pairs(reach, (0,), only=("cvae_explor",))
    # A variant must have a new name and vary a condition the study has.
    with pytest.raises(ValueError, match="variant 'cvae'"):
        goal_transfer_study(
            name="x",
            task="fetch_reach",
            settings=("far_left",),
            schedule=_schedule(),
            thresholds=(0.9,),
            question="?",
            variants=(Variant(name="cvae", label="(c)", changes=()),),
        )


def test_a_policy_variant_is_a_chain_of_its_own_from_the_best_earlier_policy():
    from experiments import studies

    reach = studies.get("goal_transfer_fetch_reach")
    for variant, twin in (("both_relative", "cvae_relative"), ("both_explore", "cvae_explore")):
        chain = [c for c in reach.cells if c.condition == variant]
        # From setting 0 on, carrying its own CVAE and the best of its own earlier policies.
        assert [c.stratum for c in chain] == list(reach.strata)
        names = [c.name for c in chain]
        assert [c.cvae_from for c in chain] == [(), *[(n,) for n in names[:-1]]]
        assert [c.policy_from for c in chain] == [tuple(names[:k]) for k in range(len(names))]
        twin_cvae = reach.cell(f"{twin}/0_far_left").config.agent.cvae
        assert all(c.config.agent.cvae == twin_cvae for c in chain)
        assert f"{variant} vs best_earlier" in {c.name for c in reach.comparisons}
    # A cell of the grid before the variants were declared is unchanged.
    assert reach.cell("both/1_far_right").policy_from == ("cvae/0_far_left",)


def _schedule():
    from experiments.studies.goal_transfer_fetch_pick_and_place import SCHEDULE

    return SCHEDULE


def test_the_carried_cvae_scores_a_policys_actions_by_their_iwae_likelihood(finished):
    """`experiments.prior_likelihood`'s measure: the IWAE estimate of log p(a | s, g) of a kept
    policy's actions under a kept CVAE; a tighter bound with more samples, far lower for actions
    the CVAE never saw, the same on a second call."""
    from experiments.evaluation import cvae_log_likelihood, policy_episodes

    toy, where = finished
    policy = _kept(where, toy, "scratch/0") / study.POLICY
    kept = _kept(where, toy, "cvae/0")
    config = json.loads((kept / "config.json").read_text())
    episodes = policy_episodes(config["task"], policy, 4, 5)
    assert episodes.action.shape[:2] == (4, 50)
    tight = cvae_log_likelihood(config, kept / study.CVAE, episodes, 0, samples=64)
    loose = cvae_log_likelihood(config, kept / study.CVAE, episodes, 0, samples=1)
    assert np.isfinite(tight) and tight >= loose
    assert cvae_log_likelihood(config, kept / study.CVAE, episodes, 0, samples=64) == tight
    away = episodes._replace(action=episodes.action + 5.0)
    assert cvae_log_likelihood(config, kept / study.CVAE, away, 0, samples=64) < tight - 1.0


def test_the_likelihood_view_scores_every_cell_that_carries_one_cvae(finished, monkeypatch):
    """`experiments.prior_likelihood` over a study's cells: cvae/1 carried cvae/0's CVAE, and
    the baseline's policy of cvae/1's stratum supplies the actions (here from the runs, which
    hold every checkpoint); a condition that carries none, or a cell fusing several, is refused."""
    from experiments import prior_likelihood

    toy, where = finished
    fused = Cell(
        name="fused/1",
        config=toy.cell("cvae/1").config,
        cvae_from=("cvae/0", "cvae/1"),
        condition="fused",
        stratum="1",
    )
    found = {"toy": toy, "fused": dataclasses.replace(toy, cells=(*toy.cells, fused))}
    monkeypatch.setattr(prior_likelihood.studies, "get", found.__getitem__)
    settings = dict(baseline="policy", episodes=2, likelihood_samples=4, results=where.run_root)
    config = prior_likelihood.PriorLikelihoodConfig(study="toy", conditions=("cvae",), **settings)
    (record,) = prior_likelihood.score(config)
    assert (record["condition"], record["step"], record["seed"]) == ("cvae", "0 -> 1", 0)
    assert np.isfinite(record["carried"]) and np.isfinite(record["trained"])
    assert record["gap"] == pytest.approx(record["trained"] - record["carried"])
    # The kept copies lack cvae/1's CVAE and policy/1's policy: nothing to score there.
    kept = dataclasses.replace(config, results=where.results)
    assert prior_likelihood.score(kept) == []
    with pytest.raises(ValueError, match="carries no CVAE"):
        prior_likelihood.score(dataclasses.replace(config, conditions=("policy",)))
    with pytest.raises(ValueError, match="fuses the CVAEs of 2 cells"):
        prior_likelihood.score(dataclasses.replace(config, study="fused", conditions=("fused",)))


def test_an_evaluation_on_another_task_acts_there_with_the_runs_own_networks(
    finished, tmp_path, monkeypatch
):
    from experiments import evaluation

    toy, where = finished
    calls = []
    monkeypatch.setattr(
        evaluation,
        "evaluate_cvae",
        lambda saved, path, *rest: (
            calls.append(("cvae", saved["task"], path.name, rest[2])) or 0.25
        ),
    )
    monkeypatch.setattr(
        evaluation,
        "evaluate_policy",
        lambda task, path, *rest, task_kwargs: (
            calls.append(("actor", task, path.name, task_kwargs)) or (0.5, None)
        ),
    )
    kept = _kept(where, toy, "cvae/0")
    elsewhere = (("task", "fetch_push"), ("reward_type", "dense"))
    # Reach's networks cannot act on push: the record says so, and nothing is evaluated.
    file = Evaluation(file="x.json", episodes=2, policy="cvae", task_settings=elsewhere)
    study.evaluate(0, file, kept, tmp_path)
    record = json.loads((tmp_path / "x.json").read_text())
    assert record["success_rate"] is None and "fetch_reach and fetch_push" in record["not_made"]
    assert calls == []
    # Where they can (the same parts), each acts on the other task (test_carry runs one).
    monkeypatch.setattr(study, "_other_layout", lambda saved, settings: None)
    for policy in ("cvae", "actor"):
        out = tmp_path / policy
        out.mkdir()
        file = Evaluation(file="x.json", episodes=2, policy=policy, task_settings=elsewhere)
        study.evaluate(0, file, where.run_dir(toy, toy.cell("cvae/0"), 0), out)
        assert json.loads((out / "x.json").read_text())["success_rate"] in (0.25, 0.5)
    assert [c[:3] for c in calls] == [
        ("cvae", "fetch_push", "cvae.npz"),
        ("actor", "fetch_push", "best.npz"),
    ]
    assert all(c[3]["reward_type"] == "dense" for c in calls)
    assert kept.exists()


def test_the_cube_to_egg_study_declares_a_prior_that_sees_named_parts_and_its_diagnosis():
    from experiments import studies

    egg = studies.get("task_transfer_hand_block_to_egg")
    source, seeing = egg.cell("source_seeing"), egg.cell("cvae_seeing")
    parts = ("hand_qpos", "hand_qvel", "goal_minus_achieved")
    assert source.config.agent.cvae.condition_on == parts == seeing.config.agent.cvae.condition_on
    assert source.config.task == "hand_block_rotate_z" and seeing.config.task == "hand_egg_rotate"
    assert seeing.cvae_from == ("source_seeing",) and not seeing.policy_from
    # Everything else as the cube's source and (c).
    unseeing = dataclasses.replace(source.config.agent.cvae, condition_on=())
    assert unseeing == egg.cell("source").config.agent.cvae
    assert {"cvae_seeing vs scratch", "cvae_seeing vs cvae"} <= {c.name for c in egg.comparisons}
    for name in ("source", "source_seeing"):
        files = {e.file: e for e in egg.cell(name).evaluations}
        assert set(files) == {"cvae_own.json", "cvae_target.json", "actor_target.json"}
        assert dict(files["cvae_target.json"].task_settings) == {"task": "hand_egg_rotate"}
        assert not any(e.required for e in files.values())


def test_the_cube_to_egg_jump_start_is_c_seeing_with_the_explorer_hold_and_cheap_step():
    """(c''') on the egg is (c'') on the same source CVAE with only the explorer share, the
    hold, alpha's start and the cheap step's settings changed, and is compared with both."""
    from experiments import studies
    from experiments.studies._task_transfer import task_transfer_study

    egg = studies.get("task_transfer_hand_block_to_egg")
    seeing, jump = egg.cell("cvae_seeing"), egg.cell("cvae_seeing_jumpstart")
    assert jump.cvae_from == ("source_seeing",) and not jump.policy_from
    cvae = jump.config.agent.cvae
    assert (cvae.prior_eps, cvae.hold_cycles, cvae.kl_weight_start) == (0.3, 100, 20.0)
    assert (cvae.batch_size, cvae.update_every, cvae.train_rows) == (256, 2, "kept")
    undone = dataclasses.replace(
        cvae,
        prior_eps=0.0,
        hold_cycles=0,
        kl_weight_start=None,
        batch_size=None,
        kl_samples=8,
        update_every=1,
        train_rows="first",
    )
    # The width is the carried CVAE's (the source's): the cheap step's 128 x 2 would not load.
    assert undone == seeing.config.agent.cvae and cvae.hidden_sizes == (256, 256)
    assert dataclasses.replace(jump.config, agent=seeing.config.agent) == seeing.config
    names = {c.name for c in egg.comparisons}
    assert {"cvae_seeing_jumpstart vs scratch", "cvae_seeing_jumpstart vs cvae_seeing"} <= names
    assert egg.label("cvae_seeing_jumpstart").startswith("(c''')")
    # (a) again on the seeing conditions' host: scratch's runs, met by each seeing condition.
    here = egg.cell("scratch_here")
    assert here.config == egg.cell("scratch").config and not (here.cvae_from or here.policy_from)
    assert {
        "scratch_here vs scratch",
        "cvae_seeing vs scratch_here",
        "cvae_seeing_jumpstart vs scratch_here",
    } <= names
    assert "cvae vs scratch_here" not in names
    # A variant on a source CVAE that does not exist is refused.
    base = egg.cell("scratch").config
    with pytest.raises(ValueError, match="need seeing"):
        task_transfer_study(
            name="x",
            question="x",
            source=base,
            target=base,
            guidance=seeing.config.agent.cvae,
            thresholds=(0.1,),
            seeing_variants=(("v", "v", ()),),
        )


@pytest.mark.parametrize(
    "variant, change, default",
    [("source_own_goals", "hindsight_weight", 1.0), ("source_distilled", "actions", "behaviour")],
)
def test_the_cube_source_variants_are_source_seeing_but_for_their_cvaes_data(
    variant, change, default
):
    """The egg study's source variants learn the cube exactly as `source_seeing` does (their
    CVAE guides nothing) but for their CVAE's data (the episodes' own goals alone; the actor's
    actions), evaluate that CVAE alone on the cube and on the egg (required) and keep it; each
    is compared with `source_seeing`."""
    from experiments import studies

    egg = studies.get("task_transfer_hand_block_to_egg")
    seeing, own = egg.cell("source_seeing"), egg.cell(variant)
    assert getattr(own.config.agent.cvae, change) != default
    assert not own.config.agent.cvae.guides
    undone = dataclasses.replace(own.config.agent.cvae, **{change: default})
    assert dataclasses.replace(own.config, agent=seeing.config.agent) == seeing.config
    assert undone == seeing.config.agent.cvae
    assert own.stratum == "hand_block_rotate_z" and own.keeps == (study.CVAE,)
    files = {e.file: e for e in own.evaluations}
    assert files["cvae_own.json"].required and files["cvae_target.json"].required
    assert not files["actor_target.json"].required
    assert f"{variant} vs source_seeing" in {c.name for c in egg.comparisons}


def test_the_distilled_jumpstart_is_the_jumpstart_on_the_distilled_cvae():
    """(c''') on the distilled cube CVAE carries `source_distilled`'s CVAE, goes on learning
    the egg actor's actions, is (c''') otherwise, and is compared with (c''') itself; a
    seeing variant from a source the study does not have is an error naming those it has."""
    from experiments import studies
    from experiments.studies import _task_transfer

    egg = studies.get("task_transfer_hand_block_to_egg")
    jump, distilled = egg.cell("cvae_seeing_jumpstart"), egg.cell("cvae_distilled_jumpstart")
    assert jump.cvae_from == ("source_seeing",) and distilled.cvae_from == ("source_distilled",)
    assert distilled.config.agent.cvae.actions == "actor"
    undone = dataclasses.replace(distilled.config.agent.cvae, actions="behaviour")
    assert undone == jump.config.agent.cvae
    names = {c.name for c in egg.comparisons}
    for baseline in ("scratch", "cvae_seeing", "scratch_here", "cvae_seeing_jumpstart"):
        assert f"cvae_distilled_jumpstart vs {baseline}" in names
    source = egg.cell("source").config
    with pytest.raises(ValueError, match="unknown source 'source_x'; known: source_seeing"):
        _task_transfer.task_transfer_study(
            name="x",
            question="x",
            source=source,
            target=egg.cell("scratch").config,
            guidance=egg.cell("cvae").config.agent.cvae,
            thresholds=(0.1,),
            seeing=("hand_qpos",),
            seeing_variants=(("v", "v", (), "source_x"),),
        )


def test_the_seeing_conditions_and_scratch_here_keep_what_the_likelihood_view_reads():
    """Where the egg's transfer is lost, in likelihood: the seeing conditions keep their CVAE
    after the egg (evaluated alone there) and scratch_here its best policy, though no later
    cell reads them (a kept copy without them keeps them from its finished run, else trains
    again); the other target conditions keep nothing."""
    from experiments import studies

    egg = studies.get("task_transfer_hand_block_to_egg")
    files = study.handoffs(egg)
    assert files["cvae_seeing"] == files["cvae_seeing_jumpstart"] == (study.CVAE,)
    assert files["scratch_here"] == (study.POLICY,)
    assert all(not files[name] for name in ("scratch", "cvae", "both", "cvae_fused"))
    assert egg.cell("cvae_seeing").keeps == (study.CVAE,)
    assert egg.cell("scratch_here").keeps == (study.POLICY,)
    with pytest.raises(ValueError, match="keeps"):
        dataclasses.replace(egg.cell("scratch_here"), keeps=("checkpoints/latest.npz",))
    for name, policy in (("cvae_seeing", "cvae"), ("scratch_here", "actor")):
        (evaluation,) = egg.cell(name).evaluations
        assert (evaluation.file, evaluation.policy) == (f"{policy}_own.json", policy)
        assert evaluation.required and not evaluation.task_settings


def test_the_cheap_guided_step_differs_from_c_only_in_its_rows_width_samples_and_steps():
    """The cheap arm is (c) of setting 0 with the CVAE's rows, width, KL samples, update rate
    and the choice of its rows (the kept ones) changed, and nothing else."""
    from experiments import studies

    cost = studies.get("guidance_cost_fetch_pick_and_place")
    goal = studies.get("goal_transfer_fetch_pick_and_place")
    full = goal.cell("cvae/0_far_left")
    cvae = cost.cell("cvae_cheap/0_far_left").config.agent.cvae
    cheap = (
        cvae.batch_size,
        cvae.hidden_sizes,
        cvae.kl_samples,
        cvae.update_every,
        cvae.train_rows,
    )
    assert cheap == (256, (128, 128), 4, 2, "kept")
    same = dataclasses.replace(
        cvae,
        batch_size=None,
        hidden_sizes=(256, 256),
        kl_samples=8,
        update_every=1,
        train_rows="first",
    )
    assert same == full.config.agent.cvae and cvae.kl_min_std == 0.2
    cell = cost.cell("cvae_cheap/0_far_left")
    assert dataclasses.replace(cell.config, agent=full.config.agent) == full.config
    assert cell.stratum == full.stratum and not cell.needs
    # (c) and scratch are read from the goal-transfer study, never trained here.
    for name in ("cvae/0_far_left", "scratch/0_far_left"):
        assert cost.cell(name).study == goal.name
    assert {"cvae_cheap vs scratch", "cvae_cheap vs cvae"} <= {c.name for c in cost.comparisons}


def test_the_pick_and_place_variants_take_the_cheap_step_seeing_only_relative_parts():
    """(c'), (c''), (d') and (d'') on pick-and-place are the cheap arm's CVAE with only the
    goal-relative parts in its condition (and (c'')/(d'') acting a share of the steps), and
    their labels say so."""
    from experiments import studies
    from experiments.studies.goal_transfer_fetch_pick_and_place import RELATIVE

    goal = studies.get("goal_transfer_fetch_pick_and_place")
    cheap = studies.get("guidance_cost_fetch_pick_and_place").cell("cvae_cheap/0_far_left")
    for name, prior_eps in (
        ("cvae_relative", 0.0),
        ("cvae_explore", 0.3),
        ("both_relative", 0.0),
        ("both_explore", 0.3),
    ):
        cvae = goal.cell(f"{name}/1_far_right").config.agent.cvae
        expected = dataclasses.replace(
            cheap.config.agent.cvae, condition_on=RELATIVE, prior_eps=prior_eps
        )
        assert cvae == expected, name
        assert goal.label(name).endswith("1.3 x step")
    assert goal.label("cvae") == "(c) accumulating CVAE"


def test_scratch_here_is_scratch_again_at_the_named_settings_and_every_variant_meets_it():
    from experiments import studies

    goal = studies.get("goal_transfer_fetch_pick_and_place")
    here = [cell for cell in goal.cells if cell.condition == "scratch_here"]
    assert [cell.name for cell in here] == ["scratch_here/1_far_right"]
    for cell in here:
        scratch = goal.cell(cell.name.replace("scratch_here", "scratch"))
        assert cell.config == scratch.config and cell.stratum == scratch.stratum
        assert cell.policy_from == cell.cvae_from == cell.evaluations == ()
    compared = {(c.condition, c.baseline) for c in goal.comparisons}
    assert ("scratch_here", "scratch") in compared
    variants = ("cvae_relative", "cvae_explore", "both_relative", "both_explore")
    assert {(v, "scratch_here") for v in variants} <= compared
    assert not any(c.baseline == "scratch_here" for c in goal.comparisons if c.condition == "cvae")
    # A study that names no setting has neither the cells nor their comparisons.
    reach = studies.get("goal_transfer_fetch_reach")
    assert not any("scratch_here" in (c.condition, c.baseline) for c in reach.comparisons)
    assert not any(cell.condition == "scratch_here" for cell in reach.cells)


def test_a_variant_can_start_from_its_twins_setting_0_run():
    from experiments import studies
    from experiments.studies._goal_transfer import Variant, goal_transfer_study

    goal = studies.get("goal_transfer_fetch_pick_and_place")
    names = {cell.name for cell in goal.cells}
    for both, cvae in (("both_relative", "cvae_relative"), ("both_explore", "cvae_explore")):
        # No setting-0 run of its own: its chain starts from (c')'s or (c'')'s, as (d) from (c)'s.
        assert f"{both}/0_far_left" not in names
        first = goal.cell(f"{both}/1_far_right")
        assert first.policy_from == first.cvae_from == (f"{cvae}/0_far_left",)
        assert goal.cell(f"{both}/2_near_left").policy_from == (
            f"{cvae}/0_far_left",
            f"{both}/1_far_right",
        )
    assert goal.cell("cvae_explore/0_far_left").condition == "cvae_explore"
    # (c''') differs from (c'') only by its KL's jump start, which needs a carried CVAE: its
    # chain starts from (c'')'s setting-0 run and then carries its own CVAE (no policy).
    assert "cvae_jumpstart/0_far_left" not in names
    jump = goal.cell("cvae_jumpstart/1_far_right")
    assert jump.cvae_from == ("cvae_explore/0_far_left",) and jump.policy_from == ()
    assert goal.cell("cvae_jumpstart/2_near_left").cvae_from == ("cvae_jumpstart/1_far_right",)
    assert jump.config.agent.cvae.kl_weight_start == 20.0 and jump.config.agent.cvae.hold_cycles
    assert goal.cell("cvae_explore/1_far_right").config.agent.cvae.kl_weight_start is None
    # Reach's keep setting-0 runs of their own.
    reach = studies.get("goal_transfer_fetch_reach")
    assert "both_explore/0_far_left" in {cell.name for cell in reach.cells}
    # A twin of other changes (beyond those that need a carried CVAE), or one the same at
    # setting 0 and after (no earlier policy, nothing else), is refused.
    from experiments.studies.goal_transfer_fetch_pick_and_place import SCHEDULE

    c = Variant(name="cvae_x", label="x", changes=(("kl_samples", 2),))
    for twin in (
        Variant(name="both_x", label="y", changes=(), policy=True, first_setting_of="cvae_x"),
        Variant(name="both_x", label="y", changes=c.changes, first_setting_of="cvae_x"),
        Variant(
            name="both_x", label="y", changes=(("kl_weight_start", 1.0),), first_setting_of="cvae_x"
        ),
    ):
        with pytest.raises(ValueError, match="'both_x' starts from the setting-0 run of 'cvae_x'"):
            goal_transfer_study(
                name="x",
                task="fetch_pick_and_place",
                settings=("far_left", "far_right"),
                schedule=SCHEDULE,
                thresholds=(0.5,),
                question="?",
                variants=(c, twin),
            )


def test_pruning_removes_the_hand_offs_nothing_left_reads_and_a_new_reader_retrains(
    finished, tmp_path
):
    from experiments.study_prune import prune, prune_text

    toy, where = finished
    clone = study.Where(tmp_path / "runs", tmp_path / "results")
    shutil.copytree(where.results, clone.results)
    # `--cells scratch/0`: that cell's hand-off only.
    removed = prune(toy, (0,), clone, only=("scratch/0",))
    assert [p.relative_to(_kept(clone, toy, "scratch/0")).as_posix() for p, _ in removed] == [
        study.POLICY
    ]
    assert study.handoff_present(_kept(clone, toy, "cvae/0"), (study.CVAE,))
    # A source that every seed's cell reads (a shared task-transfer source) keeps its hand-off.
    shared = dataclasses.replace(
        toy,
        cells=tuple(
            dataclasses.replace(c, needs_seed=0) if c.name == "cvae/1" else c for c in toy.cells
        ),
    )
    assert prune(shared, (0,), clone) == []
    # Every reader is kept: the rest goes, with its listing; the curves and evaluations stay.
    removed = prune(toy, (0,), clone)
    assert [p.name for p, _ in removed] == ["cvae.npz"]
    assert "removed 1 kept hand-offs" in prune_text(toy, removed)
    for name in ("scratch/0", "cvae/0"):
        assert not (_kept(clone, toy, name) / "checkpoints").exists()
        assert not (_kept(clone, toy, name) / study.HANDOFF).exists()
        assert (_kept(clone, toy, name) / "metrics.jsonl").exists()
    assert (_kept(clone, toy, "policy/1") / "standard_eval.json").exists()
    steps = study.plan(toy, (0,), clone)
    assert study.plan_text(toy, steps).splitlines()[-1] == "to train: 0, kept: 4, waiting: 0"
    assert prune(toy, (0,), clone) == []
    # A reader to run again (its kept copy gone) trains its source again for the hand-off.
    shutil.rmtree(_kept(clone, toy, "cvae/1"))
    steps = {s.key: s for s in study.plan(toy, (0,), clone)}
    assert steps["cvae/0/seed_0"].why == "again: its kept copy lacks a hand-off"


def test_a_cell_that_reads_a_cvae_of_another_shape_or_none_is_refused_when_declared():
    """A carried CVAE loads into the reading run's networks: a width, latent size or
    condition that differs from its source's, or a source that trains no CVAE, is an error
    naming both cells when the study is declared, not after the source has trained."""
    toy = _toy()
    guided = toy.cell("cvae/0").config
    cvae = guided.agent.cvae

    def reader(**changes) -> Study:
        config = dataclasses.replace(
            guided,
            agent=dataclasses.replace(guided.agent, cvae=dataclasses.replace(cvae, **changes)),
        )
        cell = dataclasses.replace(toy.cell("cvae/1"), config=config)
        return dataclasses.replace(toy, cells=(*toy.cells[:3], cell))

    assert reader().cell("cvae/1").cvae_from == ("cvae/0",)  # as declared: accepted
    for field, value in (
        ("hidden_sizes", (7,)),
        ("latent_dim", 3),
        ("condition_on", ("goal_minus_achieved",)),
    ):
        with pytest.raises(
            ValueError, match=f"cvae/1 reads the CVAE of cvae/0, whose agent.cvae.{field}"
        ):
            reader(**{field: value})
    unguided = dataclasses.replace(toy.cell("cvae/1"), cvae_from=("scratch/0",))
    with pytest.raises(ValueError, match="reads the CVAE of scratch/0, which trains none"):
        dataclasses.replace(toy, cells=(*toy.cells[:3], unguided))
