"""The seed paper's example (Swirski & Dodgson, ETRA 2014, section 4) in eyeray's Python
library: a camera, two infrared LEDs and a sun, the eye 20 % closed with a light iris, 50
samples per pixel; then the image, the labels and the ground truth's pupil ellipse and
glints. eyeray's lights are spheres, so the sun is a distant sphere of the sun's angular size
(0.53 degrees) with about the irradiance of sunlight around 850 nm (40 W/m^2 over the band).

    PYTHONPATH=build/python python3 python/examples/seed_paper.py [OUTPUT_DIR]
"""

import math
import os
import sys

import eyeray


def make_scene(width=640, height=480):
    scene = eyeray.Scene()
    scene.camera.position_mm = [0.0, -12.0, 70.0]
    scene.camera.look_at_mm = [0.0, 0.0, 10.0]
    scene.camera.resolution_px = [width, height]
    scene.camera.focal_length_mm = 6.0 * width / 640
    scene.camera.pixel_pitch_um = 6.0
    scene.camera.f_number = 4.0
    scene.eye.gaze.target_mm = [0.0, -60.0, 1000.0]
    scene.leds = [
        {"position_mm": [-25.0, -12.0, 68.0], "radius_mm": 1.5, "radiant_intensity_mw_sr": 5.0},
        {"position_mm": [25.0, -12.0, 68.0], "radius_mm": 1.5, "radiant_intensity_mw_sr": 5.0},
        # The sun, 5 m away above and to the side: radius 5000 tan(0.265 deg) = 23 mm,
        # intensity E d^2 = 0.04 mW/mm^2 (5000 mm)^2 = 1e6 mW/sr.
        {"position_mm": [2000.0, 4000.0, 2236.0], "radius_mm": 5000.0 * math.tan(math.radians(0.265)),
         "radiant_intensity_mw_sr": 1.0e6, "viewing_angle_deg": 179.0},
    ]
    scene.eyelids.closedness = 0.2
    scene.face = {}
    scene.render.materials.iris_texture = "light"
    scene.render.samples_per_pixel = 50
    return scene


def main(output_directory="out/seed-paper", width=640, height=480, threads=None):
    scene = make_scene(width, height)
    result = scene.render(threads=threads)
    truth = result.truth
    pupil = truth["pupil"]["ellipse"]
    print("pupil ellipse: centre", pupil["centre_px"], "semi-axes", pupil["semi_axes_px"], "angle", pupil["angle_deg"])
    for glint in truth["glints"]:
        print("glint of LED", glint["led"], "at", glint["p_img_px"], "visible" if glint["visible"] else "not visible")
    os.makedirs(output_directory, exist_ok=True)
    scene.save(os.path.join(output_directory, "scene.json"))
    eyeray.write_png(os.path.join(output_directory, "image.png"), result.image)
    eyeray.write_png(os.path.join(output_directory, "labels.png"), result.labels)
    print("wrote scene.json, image.png and labels.png into", output_directory)
    return scene, result


if __name__ == "__main__":
    main(*(sys.argv[1:2] or []))
