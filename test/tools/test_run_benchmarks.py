"""`tools/run_benchmarks` (what `make bench` runs): every benchmark listed, sections kept."""

from __future__ import annotations

import importlib.machinery
import importlib.util
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture()
def runner(tmp_path, monkeypatch):
    loader = importlib.machinery.SourceFileLoader("run_benchmarks",
                                                  str(ROOT / "tools" / "run_benchmarks"))
    spec = importlib.util.spec_from_loader("run_benchmarks", loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    bench = tmp_path / "bench"
    bench.mkdir()
    monkeypatch.setattr(module, "ROOT", tmp_path)
    monkeypatch.setattr(module, "OUTPUT", tmp_path / "benchmarks.md")
    return module, bench


def test_every_benchmark_of_the_bench_folder_is_run():
    loader = importlib.machinery.SourceFileLoader("rb", str(ROOT / "tools" / "run_benchmarks"))
    spec = importlib.util.spec_from_loader("rb", loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    files = {p.stem[len("bench_"):] for p in (ROOT / "bench").glob("bench_*.py")}
    assert set(module.BENCHMARKS) == files


def test_a_run_replaces_its_section_and_keeps_the_others(runner, monkeypatch):
    module, bench = runner
    for name, text in (("one", "print('first')"), ("two", "print('second')"),
                       ("bad", "import sys; print('half'); sys.exit(3)")):
        (bench / f"bench_{name}.py").write_text(f'"""Title {name}.\n\nWhat {name} does.\n"""\n'
                                                f"{text}\n")
    monkeypatch.setattr(module, "BENCHMARKS", {"one": [], "two": ["--x"], "bad": []})
    monkeypatch.setattr(module, "revision", lambda: "abc123")
    assert module.main([]) == 1                 # one failed: the others still run
    page = module.OUTPUT.read_text()
    assert page.index("## Title one") < page.index("## Title two") < page.index("## Title bad")
    assert "- command: `python bench/bench_two.py --x`" in page
    assert "What two does." in page and "exit status 3" in page and "half" in page
    (bench / "bench_one.py").write_text('"""Title one."""\nprint("again")\n')
    assert module.main(["one"]) == 0
    page = module.OUTPUT.read_text()
    assert "again" in page and "first" not in page
    assert "second" in page and "exit status 3" in page    # kept as they were
    assert page.count("<!-- benchmark: one -->") == 1
    assert module.main(["nope"]) == 64


def test_the_section_text_is_the_first_prose_paragraph_not_a_usage_block(runner):
    module, bench = runner
    path = bench / "bench_x.py"
    path.write_text('"""Title x.\n\nRun from the project root::\n\n    tools/netns-exec python '
                    'bench/bench_x.py\n\nWhat x measures.\n"""\n')
    assert module.summary_of(path) == ("Title x", "What x measures.")


def test_the_revision_is_local_only_where_more_than_this_output_changed(runner):
    module, bench = runner
    root = module.ROOT

    def git(*args):
        subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=root,
                       check=True, capture_output=True)

    (bench / "bench_x.py").write_text("print(1)\n")
    module.OUTPUT.write_text("before\n")
    git("init", "-q")
    git("add", ".")
    git("commit", "-q", "-m", "x")
    module.OUTPUT.write_text("a section written by this run\n")
    assert "with local changes" not in module.revision()
    (bench / "bench_x.py").write_text("print(2)\n")
    assert module.revision().endswith(" with local changes")
