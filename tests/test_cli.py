"""The command line: user errors are one clear line and exit 2, never a traceback."""

import subprocess
import sys

from stargazer.cli import main


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "stargazer", *args], capture_output=True, text=True, timeout=120)


def test_help_lists_every_command():
    out = run_cli("--help")
    assert out.returncode == 0
    for cmd in ("demo", "run", "replay", "cut", "tree", "train", "eval", "listen", "node", "bench", "calibrate"):
        assert cmd in out.stdout


def test_no_command_prints_help_and_exits_2(capsys):
    assert main([]) == 2
    assert "COMMAND" in capsys.readouterr().out


def test_malformed_tree_is_located_without_traceback(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("main:\n  sequence:\n    - cue: raise_hand for 1.0s\n    - shot: [unclosed\n")
    out = run_cli("tree", "check", str(bad))
    assert out.returncode == 2
    assert out.stderr.startswith(f"{bad}:")
    assert "Traceback" not in out.stderr


def test_os_errors_on_user_paths_are_one_line(tmp_path):
    a_file = tmp_path / "not-a-dir"
    a_file.write_text("x")
    out = run_cli("cut", str(a_file / "sub"))
    assert out.returncode == 2
    assert "Traceback" not in out.stderr and out.stderr.strip()


def test_monitor_node_with_a_camera_it_cannot_open_is_one_line(tmp_path):
    out = run_cli("node", "monitor", "--camera", str(tmp_path / "missing.mp4"), "--duration", "1")
    assert out.returncode == 2
    assert "cannot open camera source" in out.stderr and "Traceback" not in out.stderr
    out = run_cli("node", "monitor", "--size", "10")
    assert out.returncode == 2 and "expected WIDTHxHEIGHT" in out.stderr


def test_checking_a_file_does_not_load_the_robot_the_planner_or_scipy():
    """``stargazer tree check`` and ``run``'s file checks answer within a second: the command line
    imports only the chosen command's module, and the session and robot packages load lazily."""
    import subprocess
    import sys

    code = ("import sys; import stargazer.cli as c; c.build_parser(only='tree'); c.build_parser(only='run'); "
            "print(sorted(m for m in ('scipy', 'pinocchio', 'casadi', 'pybullet', 'torch') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
