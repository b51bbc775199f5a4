"""Issue #26 item 9: one clear line for a missing output folder and for a scene's unknown robot.

No raw ``[Errno 2] No such file or directory`` text: the message names the argument, the file and
the folder that is missing (or is a file); a scene whose ``robot`` is neither a preset nor a robot
file is refused when it is loaded, naming the scene file and the key ``robot``.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from snakeik.cli import main
from snakeik.safety.scene import SceneError, load_scene

#: (argv with {D} the missing folder and {T} a targets CSV, the argument that names the file).
MISSING_FOLDER = [
    (["ik", "--input", "{T}", "--output", "{D}/o.csv"], "--output"),
    (["export", "paper-4link", "-o", "{D}/x.urdf"], "--output"),
    (["export", "paper-4link", "--output", "{D}/x.xml"], "--output"),
    (["import", "{U}", "-o", "{D}/r.toml"], "--output"),
    (["path", "paper_fig9", "--output", "{D}/traj.csv"], "--output"),
    (["path", "paper_fig9", "--plot", "{D}/p.png"], "--plot"),
    (["follow", "lumen_demo", "--output", "{D}/traj.csv"], "--output"),
    (["follow", "lumen_demo", "--plot", "{D}/p.png"], "--plot"),
    (["follow", "lumen_demo", "--animate", "{D}/a.gif"], "--animate"),
    (["teleop", "--input", "{T}", "--output", "{D}/c.csv"], "--output"),
    (["plan", "paper_fig9", "--goal", "0.2", "0", "0.2", "0", "--output", "{D}/t.csv"], "--output"),
    (["view", "--state-file", "{D}/s.json", "--no-browser"], "--state-file"),
]


def _fill(argv: list[str], tmp_path: Path, folder: Path) -> list[str]:
    targets = tmp_path / "t.csv"
    targets.write_text("x,y,z\n100,0,50\n")
    urdf = tmp_path / "r.urdf"
    if not urdf.exists():
        assert main(["export", "paper-4link", "-o", str(urdf)]) == 0
    return [
        a.replace("{T}", str(targets)).replace("{U}", str(urdf)).replace("{D}", str(folder)) for a in argv
    ]


@pytest.mark.parametrize(("argv", "flag"), MISSING_FOLDER, ids=lambda v: v if isinstance(v, str) else v[0])
def test_missing_output_folder_is_one_line_naming_argument_and_folder(argv, flag, tmp_path, capsys):
    folder = tmp_path / "no" / "such"
    filled = _fill(argv, tmp_path, folder)
    capsys.readouterr()
    assert main(filled) == 2
    err = capsys.readouterr().err
    target = next(a for a in filled if a.startswith(str(folder)))
    assert err == f"snakeik {argv[0]}: error: {flag} {target!r}: folder {str(folder)!r} does not exist\n"
    assert not folder.exists()


@pytest.mark.parametrize(("argv", "flag"), MISSING_FOLDER, ids=lambda v: v if isinstance(v, str) else v[0])
def test_a_file_where_the_folder_should_be(argv, flag, tmp_path, capsys):
    folder = tmp_path / "afile"
    folder.write_text("not a folder\n")
    filled = _fill(argv, tmp_path, folder)
    capsys.readouterr()
    assert main(filled) == 2
    err = capsys.readouterr().err
    target = next(a for a in filled if a.startswith(str(folder)))
    assert err == f"snakeik {argv[0]}: error: {flag} {target!r}: {str(folder)!r} is not a folder\n"
    assert folder.read_text() == "not a folder\n"


def test_an_errno_text_never_reaches_the_user_from_a_subprocess(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "snakeik", "export", "paper-4link", "-o", str(tmp_path / "x" / "r.urdf")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Errno" not in proc.stderr and "Traceback" not in proc.stderr


# --------------------------------------------------------------------------- scene robot key
def _scene(tmp_path: Path, robot: str) -> Path:
    p = tmp_path / "s.toml"
    p.write_text(
        f'robot = "{robot}"\nobstacles = []\n[path]\ntype = "points"\npoints = [[100, 0, 50], [90, 10, 50]]\n'
    )
    return p


def test_scene_with_unknown_robot_preset_names_file_and_key(tmp_path):
    p = _scene(tmp_path, "nope")
    want = rf"^{p.name}: robot: unknown robot preset 'nope'; known: paper-2link"
    with pytest.raises(SceneError, match=want):
        load_scene(p)


def test_scene_with_missing_robot_file_names_file_and_key(tmp_path):
    p = _scene(tmp_path, "gone.json")
    want = rf"^{p.name}: robot: robot file '{tmp_path / 'gone.json'}' not found$"
    with pytest.raises(SceneError, match=want):
        load_scene(p)


def test_scene_with_a_robot_file_still_loads(tmp_path):
    import snakeik

    snakeik.preset("paper-2link").save(tmp_path / "r.json")
    scene = load_scene(_scene(tmp_path, "r.json"))
    assert scene.make_robot().n == 2


@pytest.mark.parametrize("command", ["path", "follow", "plan", "view", "ik"])
def test_cli_with_a_bad_scene_robot_is_one_line(command, tmp_path, capsys):
    p = _scene(tmp_path, "nope")
    argv = {
        "path": ["path", str(p)],
        "follow": ["follow", str(p)],
        "plan": ["plan", str(p), "--goal", "0", "0", "0", "0"],
        "view": ["view", str(p), "--no-browser"],
        "ik": ["ik", "--obstacles", str(p), "100", "0", "50"],
    }[command]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"snakeik {command}: error: {p.name}: robot: unknown robot preset 'nope'"), err
    assert err.count("\n") == 1
