"""pytest of the Python library against the command line and the scene parser: the same
scene rendered by `import eyeray` and by `eyeray render` gives the same radiance, labels and
truth, bit for bit; truth() is `eyeray truth`; fields are attributes checked as they are set;
files load and save; the seed paper's example runs."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import eyeray

CLI = os.environ.get("EYERAY_CLI", "build/eyeray")
SOURCE = os.environ.get("EYERAY_SOURCE_DIR", ".")

SMALL = {
    "camera": {"position_mm": [8, -24, 36], "look_at_mm": [0, 0, 10], "resolution_px": [64, 48],
               "focal_length_mm": 0.35, "pixel_pitch_um": 3, "f_number": 4},
    "eye": {"pupil_radius_mm": 2.5, "gaze": {"horizontal_deg": 10}},
    "leds": [{"position_mm": [-12, -20, 34], "radius_mm": 0.5}, {"position_mm": [20, -16, 30], "radius_mm": 0.5}],
    "eyelids": {"closedness": 0.2},
    "render": {"samples_per_pixel": 8, "coverage_samples_per_axis": 2},
}


def cli(*args):
    return subprocess.run([CLI, *args], capture_output=True, text=True)


def test_render_gives_the_numbers_of_the_command_line(tmp_path):
    scene = eyeray.Scene.from_dict(SMALL)
    scene.sensor = {"preset": "machine_vision_nir", "exposure_ms": 20}
    path = tmp_path / "scene.json"
    scene.save(path)
    done = cli("render", str(path), "-o", str(tmp_path / "out"), "--threads", "2")
    assert done.returncode == 0, done.stderr
    result = scene.render(threads=1)
    exr = eyeray.read_exr(str(tmp_path / "out" / "radiance.exr"))
    assert result.radiance.dtype == np.float32 and result.radiance.shape == (48, 64)
    assert np.array_equal(result.radiance, exr["Y"])
    assert np.array_equal(result.labels, eyeray.read_png(str(tmp_path / "out" / "labels.png")))
    assert np.array_equal(result.eyes, eyeray.read_png(str(tmp_path / "out" / "eyes.png")))
    assert np.array_equal(result.image, eyeray.read_png(str(tmp_path / "out" / "image.png")))
    assert np.array_equal(result.sensor, eyeray.read_png(str(tmp_path / "out" / "sensor.png")))
    coverage = eyeray.read_exr(str(tmp_path / "out" / "coverage.exr"))
    assert set(coverage) == {"coverage." + name for name in result.coverage}
    for name, plane in result.coverage.items():
        assert np.array_equal(plane, coverage["coverage." + name]), name
    with open(tmp_path / "out" / "truth.json") as f:
        assert result.truth == json.load(f)
    assert result.labels.max() > 0 and result.image.dtype == np.uint8


def test_truth_is_eyeray_truth(tmp_path):
    scene = eyeray.Scene.load(os.path.join(SOURCE, "examples", "near-eye-face.json"))
    done = cli("truth", os.path.join(SOURCE, "examples", "near-eye-face.json"))
    assert done.returncode == 0, done.stderr
    assert scene.truth() == json.loads(done.stdout)
    # A moving scene's truth carries its motion, as the command line's does.
    moving = eyeray.Scene.load(os.path.join(SOURCE, "examples", "saccade-blur.json"))
    assert moving.truth()["motion"]["shutter"] == "global"


def test_fields_are_attributes_checked_as_they_are_set():
    scene = eyeray.Scene.from_dict(SMALL)
    assert scene.eye.pupil_radius_mm == 2.5
    assert scene.camera.resolution_px == [64, 48]
    assert not scene.eye.kappa_horizontal_deg  # not set: its default applies
    scene.eye.pupil_radius_mm = 3.0
    scene.render.materials.iris_texture = "dark"  # a section both attribute and scene.render()
    scene.truth.pupil_contour_points = 32
    scene.leds[1].radiant_intensity_mw_sr = 7.5
    scene.leds.append({"position_mm": [0, -30, 40], "radius_mm": 0.5})
    assert len(scene.leds) == 3 and scene.leds[2].position_mm == [0, -30, 40]
    assert scene.to_dict()["render"]["materials"]["iris_texture"] == "dark"
    # Refused: a misspelt field, a value out of range, a wrong type; each names the field,
    # and the scene keeps its value.
    with pytest.raises(eyeray.SceneError) as e:
        scene.eye.pupil_radius = 2.0
    assert "eye.pupil_radius: unknown key" in e.value.args[0][0]
    with pytest.raises(eyeray.SceneError) as e:
        scene.eye.pupil_radius_mm = 9.0
    assert e.value.args[0] == ["eye.pupil_radius_mm = 9.0: must be less than eye.iris_radius_mm = 6.0"]
    assert scene.eye.pupil_radius_mm == 3.0
    with pytest.raises(eyeray.SceneError):
        scene.eyelids.closedness = "half"
    assert scene.eyelids.closedness == 0.2
    with pytest.raises(IndexError):
        scene.leds[5].radius_mm = 1.0
    assert isinstance(eyeray.SceneError("x"), ValueError)
    del scene.eyelids
    assert not scene.eyelids
    with pytest.raises(eyeray.SceneError):
        eyeray.Scene.from_dict({"camera": {"position_mm": [0, 0, 5]}})  # inside the eye


def test_scene_files_load_and_save(tmp_path):
    scene = eyeray.Scene.load(os.path.join(SOURCE, "examples", "near-eye.json"))
    scene.eye.pupil_radius_mm = 2.2
    path = tmp_path / "saved.json"
    scene.save(path)
    again = eyeray.Scene.load(path)
    assert again.to_dict() == scene.to_dict()
    assert again.eye.pupil_radius_mm == 2.2
    assert cli("validate", str(path)).returncode == 0
    assert [p.name for p in tmp_path.iterdir()] == ["saved.json"]  # no temporary left


def test_the_seed_papers_example_runs(tmp_path):
    sys.path.insert(0, os.path.join(SOURCE, "python", "examples"))
    import seed_paper

    scene, result = seed_paper.main(str(tmp_path), 96, 72, 2)
    assert scene.eyelids.closedness == 0.2
    assert scene.render.materials.iris_texture == "light"
    assert scene.render.samples_per_pixel == 50
    assert len(scene.leds) == 3  # two LEDs and the sun
    assert result.image.shape == (72, 96)
    assert result.truth["pupil"]["ellipse"] is not None
    assert os.path.exists(tmp_path / "scene.json")
    assert np.array_equal(eyeray.read_png(tmp_path / "image.png"), result.image)
    assert np.array_equal(eyeray.read_png(tmp_path / "labels.png"), result.labels)
    assert scene.camera.resolution_px == (96, 72)  # a node equals a tuple of its values


def test_a_moving_face_renders_as_the_command_line(tmp_path):
    scene = eyeray.Scene.load(os.path.join(SOURCE, "examples", "saccade-blur.json"))
    with scene.changes():
        scene.camera.resolution_px = [48, 36]
        scene.camera.focal_length_mm = 0.21
    scene.render.samples_per_pixel = 4
    path = tmp_path / "moving.json"
    scene.save(path)
    assert cli("render", str(path), "-o", str(tmp_path / "out"), "--threads", "1").returncode == 0
    result = scene.render(threads=2)
    assert np.array_equal(result.radiance, eyeray.read_exr(tmp_path / "out" / "radiance.exr")["Y"])
    assert np.array_equal(result.sensor, eyeray.read_png(tmp_path / "out" / "sensor.png"))
    with open(tmp_path / "out" / "truth.json") as f:
        assert result.truth == json.load(f)


def test_values_are_converted_or_refused_and_a_refusal_undoes_the_change():
    scene = eyeray.Scene.from_dict(SMALL)
    scene.camera.resolution_px = [np.int64(64), 48]            # numpy inside a list
    scene.leds = ({"position_mm": (5, -20, 34), "radius_mm": np.float32(0.5)},)  # tuples inside
    assert scene.leds[0].position_mm == [5, -20, 34]
    scene.leds[0].position_mm[0] = 6
    assert scene.leds[0].position_mm == [6, -20, 34]
    scene.validate()
    for bad in (object(), float("nan"), {"a": float("inf")}):
        with pytest.raises(eyeray.SceneError):
            scene.eye.pupil_radius_mm = bad
        assert scene.eye.pupil_radius_mm == 2.5
    scene.validate()
    with pytest.raises(ValueError):
        scene.render(threads=2.5)
    with pytest.raises(ValueError):
        scene.render(threads=True)
    with pytest.raises(OSError):
        eyeray.read_png("/nonexistent/x.png")


def test_arrays_iterate_index_and_delete():
    scene = eyeray.Scene.from_dict(SMALL)
    assert list(scene.camera.position_mm) == [8, -24, 36]
    x, y = scene.camera.resolution_px
    assert (x, y) == (64, 48)
    assert np.asarray(scene.camera.position_mm).tolist() == [8, -24, 36]
    assert len([led for led in scene.leds]) == 2
    assert scene.leds[-1].position_mm == [20, -16, 30]
    with pytest.raises(IndexError):
        scene.leds[2]
    del scene.leds[0]
    assert len(scene.leds) == 1 and scene.leds[0].position_mm == [20, -16, 30]
    with pytest.raises(AttributeError):
        scene.eye.pupl_radius_mm  # a misspelt read is not a default
    assert not hasattr(scene.camera, "focal_lenght_mm")
    assert not scene.eye.kappa_horizontal_deg


def test_changes_that_are_only_valid_together(tmp_path):
    scene = eyeray.Scene.from_dict({"camera": {"position_mm": [0, 0, 60]}})
    with pytest.raises(eyeray.SceneError):
        scene.face = {}  # needs eyelids
    with scene.changes():
        scene.face = {}
        scene.eyelids = {"closedness": 0.3}
    assert scene.eyelids.closedness == 0.3
    with pytest.raises(eyeray.SceneError):
        with scene.changes():
            scene.eyelids.closedness = 0.5
            scene.eye.pupil_radius_mm = 9.0
    assert scene.eyelids.closedness == 0.3  # both undone


def test_files_as_the_command_line_reads_them(tmp_path):
    (tmp_path / "dup.json").write_text('{"camera": {"position_mm": [0, 0, 50], "position_mm": [0, 0, 60]}}')
    with pytest.raises(eyeray.SceneError) as e:
        eyeray.Scene.load(tmp_path / "dup.json")
    assert "appears twice" in e.value.args[0][0]
    (tmp_path / "nan.json").write_text('{"camera": {"position_mm": [0, 0, NaN]}}')
    with pytest.raises(eyeray.SceneError):
        eyeray.Scene.load(tmp_path / "nan.json")
    # Saved elsewhere, a relative iris image still names the same file.
    project = tmp_path / "project"
    project.mkdir()
    iris = np.zeros((1, 1), dtype=np.uint8)
    import shutil
    shutil.copy(os.path.join(SOURCE, "examples", "near-eye.json"), project / "scene.json")
    subprocess.run([CLI, "render", str(project / "scene.json"), "-o", str(project / "r"), "--spp", "1",
                    "--set", "camera.resolution_px=[16,12]", "--set", "camera.look_at_mm=[4,0,10]"],
                   check=True, capture_output=True)
    # (aimed 4 mm aside, at the iris: the centre's 0.7 mm crop is all pupil, black under LEDs off the axis)
    shutil.copy(project / "r" / "image.png", project / "iris.png")
    scene = eyeray.Scene.load(project / "scene.json")
    with scene.changes():
        scene.render.materials.iris_texture = "image"
        scene.render.materials.iris_image = "iris.png"
    (tmp_path / "other").mkdir()
    scene.save(tmp_path / "other" / "copy.json")
    assert cli("validate", str(tmp_path / "other" / "copy.json")).returncode == 0
    assert oct(os.stat(tmp_path / "other" / "copy.json").st_mode & 0o777) != oct(0o600)
    del iris
