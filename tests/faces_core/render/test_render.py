"""Pixel checks on rendered images of a synthetic sphere_head."""
from __future__ import annotations

import numpy as np
import pytest

from faces_core.render import Camera, Palette, Renderer
from faces_base.errors import UserError

SIZE = (128, 128)


def make(sphere_head, ctx, **kw):
    kw.setdefault("look", "faces")       # these tests pin the thesis look [SPEC 9]
    return Renderer(sphere_head, size=kw.pop("size", SIZE), ctx=ctx, **kw)


def pixel_at(image, sphere_head, landmark_or_point, camera=None, size=SIZE):
    point = sphere_head.positions[sphere_head.landmarks[landmark_or_point]] if isinstance(landmark_or_point, str) \
        else np.asarray(landmark_or_point)
    x, y = (camera or Camera()).project(point, size)[0]
    return image[int(y), int(x)].astype(int)


def test_background_in_the_corners(sphere_head, gl_context):
    with make(sphere_head, gl_context, colors={"background": (0.2, 0.4, 0.6)}) as r:
        image = r.render(sphere_head.positions)
    expected = np.round(np.array([0.2, 0.4, 0.6]) * 255)
    for y, x in ((0, 0), (0, -1), (-1, 0), (-1, -1)):
        assert np.abs(image[y, x] - expected).max() <= 1


def test_image_shape_and_type(sphere_head, gl_context):
    with make(sphere_head, gl_context, size=(96, 64)) as r:
        image = r.render(sphere_head.positions)
    assert image.shape == (64, 96, 3) and image.dtype == np.uint8


def test_front_facing_skin_is_brighter_than_near_the_silhouette(sphere_head, gl_context):
    with make(sphere_head, gl_context) as r:
        image = r.render(sphere_head.positions)
    front = pixel_at(image, sphere_head, (0.0, -0.05, 0.4))          # faces the light (and viewer)
    edge = pixel_at(image, sphere_head, (0.385, -0.05, 0.1))           # normal nearly sideways
    assert front.sum() > edge.sum() + 60


def test_moving_the_light_moves_the_shading(sphere_head, gl_context):
    palette = Palette.default().with_light(direction=(-1.0, 0.0, -0.3))  # rays towards -x
    with make(sphere_head, gl_context, colors=palette) as r:
        image = r.render(sphere_head.positions)
    lit = pixel_at(image, sphere_head, (0.3, -0.05, 0.26))    # subject's left: faces the light
    dark = pixel_at(image, sphere_head, (-0.3, -0.05, 0.26))
    assert lit.sum() > dark.sum() + 100


def test_pupil_is_black_and_sclera_white(sphere_head, gl_context):
    front_light = Palette.default().with_light(direction=(0.0, 0.0, -1.0))
    with make(sphere_head, gl_context, size=(256, 256), colors=front_light) as r:
        image = r.render(sphere_head.positions)
    pupil = pixel_at(image, sphere_head, "pupil_l", size=(256, 256))
    assert pupil.max() < 40
    eye = sphere_head.group("eyeball_l")
    sclera = eye[sphere_head.vertex_material[eye] == sphere_head.material_names.index("sclera")]
    nearest_front = sphere_head.positions[sclera[np.argmax(sphere_head.positions[sclera, 2])]]
    sclera_pixel = pixel_at(image, sphere_head, nearest_front, size=(256, 256))
    assert sclera_pixel.min() > 160 and sclera_pixel.max() - sclera_pixel.min() < 15


def test_pupil_has_a_small_highlight(sphere_head, gl_context):
    with make(sphere_head, gl_context, size=(256, 256)) as r:
        image = r.render(sphere_head.positions)
    x, y = Camera().project(sphere_head.positions[sphere_head.landmarks["pupil_l"]], (256, 256))[0].astype(int)
    patch = image[y - 6:y + 7, x - 6:x + 7].astype(int)
    assert patch.sum(axis=2).max() > 300        # a bright catch light near the pupil
    assert (patch.sum(axis=2) < 90).mean() > 0.3  # on an otherwise dark pupil


def test_user_colours_reach_their_material(sphere_head, gl_context):
    with make(sphere_head, gl_context) as r:
        before = r.render(sphere_head.positions)
    with make(sphere_head, gl_context, colors={"skin": (0.0, 1.0, 0.0)}) as r:
        after = r.render(sphere_head.positions)
    p_before = pixel_at(before, sphere_head, (0.0, -0.05, 0.4))
    p_after = pixel_at(after, sphere_head, (0.0, -0.05, 0.4))
    assert p_after[1] > 200 and p_after[0] < 30 and p_before[0] > 150
    # the eyes keep their colours
    assert np.array_equal(pixel_at(before, sphere_head, "pupil_l"), pixel_at(after, sphere_head, "pupil_l"))


def test_fixed_colours_cannot_be_overridden():
    with pytest.raises(UserError, match="fixed"):
        Palette.default().with_colors({"pupil": (1.0, 1.0, 1.0)})
    with pytest.raises(UserError, match="components must be in"):
        Palette.default().with_colors({"skin": (2.0, 0.0, 0.0)})


def test_blush_reddens_the_cheeks_only(sphere_head, gl_context):
    with make(sphere_head, gl_context) as r:
        plain = r.render(sphere_head.positions).astype(int)
        blush = r.render(sphere_head.positions, tint={"blush": 1.0}).astype(int)
    cheek, forehead = pixel_at(plain, sphere_head, "cheek_l"), pixel_at(plain, sphere_head, (0.0, 0.3, 0.26))
    cheek_b, forehead_b = pixel_at(blush, sphere_head, "cheek_l"), pixel_at(blush, sphere_head, (0.0, 0.3, 0.26))
    assert (cheek_b[0] - cheek_b[1]) > (cheek[0] - cheek[1]) + 30   # redder
    assert np.abs(forehead_b - forehead).max() <= 2


def test_pallor_pales_the_skin(sphere_head, gl_context):
    with make(sphere_head, gl_context) as r:
        plain = pixel_at(r.render(sphere_head.positions), sphere_head, (0.0, -0.05, 0.4))
        pale = pixel_at(r.render(sphere_head.positions, tint={"pallor": 1.0}), sphere_head, (0.0, -0.05, 0.4))
    spread = lambda p: int(p.max() - p.min())  # noqa: E731  (saturation)
    assert spread(pale) < spread(plain) - 30
    assert pale.sum() > plain.sum()


def test_wireframe_draws_edges_on_the_background(sphere_head, gl_context):
    with make(sphere_head, gl_context, mode="wire", size=(256, 256)) as r:
        image = r.render(sphere_head.positions)
    bg = np.round(np.array(r.palette.background) * 255).astype(int)
    is_bg = (np.abs(image.astype(int) - bg).max(axis=2) <= 3)
    cheek = is_bg[150:190, 60:100]
    assert 0.1 < cheek.mean() < 0.9            # lines and background both inside the face
    assert is_bg[:, :16].all()                 # outside the face: background only


def test_wireframe_hides_edges_behind_the_surface(gl_context):
    # A front square (z = 0.2) hides a diamond behind it (z = -0.2); a diamond beside
    # it stays visible.
    front = [(-0.45, -0.3, 0.2), (0.05, -0.3, 0.2), (0.05, 0.3, 0.2), (-0.45, 0.3, 0.2)]
    hidden = [(-0.2, -0.15, -0.2), (-0.05, 0.0, -0.2), (-0.2, 0.15, -0.2), (-0.35, 0.0, -0.2)]
    beside = [(x + 0.45, y, z) for x, y, z in hidden]
    quads = [front, hidden, beside]
    positions = np.array([p for q in quads for p in q], dtype=np.float32)
    triangles = np.array([(4 * k, 4 * k + 1, 4 * k + 2) for k in range(3)]
                         + [(4 * k, 4 * k + 2, 4 * k + 3) for k in range(3)], dtype=np.int32)
    from faces_core.head.head import Head

    quad_head = Head("quads", positions, triangles)
    with Renderer(quad_head, size=(200, 200), mode="wire", ctx=gl_context, look="faces") as r:
        image = r.render(positions).astype(int)
    bg = np.round(np.array(r.palette.background) * 255).astype(int)
    cam = Camera()

    def line_near(point):
        x, y = cam.project(point, (200, 200))[0].astype(int)
        patch = image[y - 1:y + 2, x - 1:x + 2]
        return bool((np.abs(patch - bg).max(axis=2) > 20).any())

    assert line_near((-0.275, 0.075, -0.2)) is False   # the hidden diamond's edge
    assert line_near((0.175, 0.075, -0.2)) is True     # the diamond beside the square
    assert line_near((-0.2, -0.3, 0.2)) is True        # the square's own edge


def test_face_where_the_head_projects_and_background_elsewhere(sphere_head, gl_context):
    with make(sphere_head, gl_context, colors={"background": (0.0, 0.0, 1.0)}) as r:
        image = r.render(sphere_head.positions).astype(int)
    centre, rim = Camera().project(np.array([[0.0, 0.0, 0.0], [0.4, 0.0, 0.0]]), SIZE)
    radius = float(rim[0] - centre[0])
    assert radius == pytest.approx(0.4 * SIZE[0], rel=0.02)     # the head box fills the frame
    ys, xs = np.mgrid[0:SIZE[1], 0:SIZE[0]]
    distance = np.hypot(xs + 0.5 - centre[0], ys + 0.5 - centre[1])
    is_bg = (np.abs(image - (0, 0, 255)).max(axis=2) <= 1)
    assert not is_bg[distance < radius - 1.5].any()           # the sphere covers its disc
    assert is_bg[distance > radius + 1.5].all()               # and nothing else
    skin = image[distance < radius - 1.5]
    assert (skin[:, 0] > skin[:, 2]).mean() > 0.9             # skin colour, not the blue background


def test_flat_shading_is_uniform_across_each_triangle(sphere_head, gl_context):
    with make(sphere_head, gl_context) as r:
        smooth = r.render(sphere_head.positions).astype(int)
        r.mode = "flat"
        flat = r.render(sphere_head.positions).astype(int)

    def same_as_neighbour(image):  # inside the face: pixels equal to the one on their right
        face = image[30:98, 30:98]
        return float((np.abs(face[:, 1:] - face[:, :-1]).max(axis=2) == 0).mean())

    # Gouraud shading varies inside a triangle; flat shading gives each triangle one colour
    assert same_as_neighbour(flat) > 3 * same_as_neighbour(smooth)
    assert same_as_neighbour(flat) > 0.25


def test_orbit_changes_the_image(sphere_head, gl_context):
    with make(sphere_head, gl_context) as r:
        front = r.render(sphere_head.positions)
    with make(sphere_head, gl_context, orbit_deg=60.0) as r:
        side = r.render(sphere_head.positions)
    assert np.abs(front.astype(int) - side.astype(int)).max(axis=2).mean() > 5
    # with the camera moved round to the subject's left (+x), the face looks to image-left
    nose = sphere_head.positions[sphere_head.landmarks["nose_tip"]]
    assert Camera(orbit_deg=60.0).project(nose, SIZE)[0, 0] < 64 - 30
    assert Camera().project(nose, SIZE)[0, 0] == pytest.approx(64, abs=1)


def test_perspective_shrinks_what_lies_behind_the_front(sphere_head, gl_context):
    front_light = Palette.default().with_light(direction=(0.0, 0.0, -1.0)).with_colors(
        {"background": (1.0, 1.0, 1.0)})   # so only the pupil itself is black
    with make(sphere_head, gl_context, projection="perspective", colors=front_light, size=(256, 256)) as r:
        persp = r.render(sphere_head.positions)
    with make(sphere_head, gl_context, colors=front_light, size=(256, 256)) as r:
        ortho = r.render(sphere_head.positions)
    bg = np.round(np.array(r.palette.background) * 255).astype(int)
    coverage = lambda im: (np.abs(im.astype(int) - bg).max(axis=2) > 3).mean()  # noqa: E731
    # the frame is fitted to the sphere_head box's front face, so the silhouette (z = 0) shrinks
    assert 0.3 < coverage(persp) < coverage(ortho) - 0.03
    # and the camera's projection agrees with the image: the pupil is where it says
    camera = Camera("perspective")
    pupil = pixel_at(persp, sphere_head, "pupil_l", camera=camera, size=(256, 256))
    assert pupil.max() < 40


def test_msaa_gives_intermediate_colours_on_the_silhouette(sphere_head, gl_context):
    skin_on_black = {"background": (0.0, 0.0, 0.0), "skin": (1.0, 1.0, 1.0)}
    palette = Palette.default().with_colors(skin_on_black)
    palette = palette.with_light(direction=(0.0, 0.0, -1.0))
    images = {}
    for samples in (0, 4):
        with make(sphere_head, gl_context, colors=palette, samples=samples) as r:
            images[samples] = r.render(sphere_head.positions)[64, :, :].astype(int).sum(axis=1)
    # along a row across the silhouette: left edge of the face near x = 64 - 0.4 * 128
    def intermediate(row):
        edge = row[:40]
        return int(((edge > 3) & (edge < edge.max() - 3)).sum())
    assert intermediate(images[4]) > intermediate(images[0])


def test_gl_objects_are_reused_across_frames(sphere_head, gl_context):
    with make(sphere_head, gl_context) as r:
        objects = (r.face_program, r.position_buffer, r.normal_buffer, r.color_buffer,
                   r.face_vao, r.msaa_framebuffer)
        glos = tuple(o.glo for o in objects)
        first = r.render(sphere_head.positions)
        for k in range(20):
            r.render(sphere_head.positions * (1.0 + 0.01 * k))
        assert tuple(o.glo for o in (r.face_program, r.position_buffer, r.normal_buffer,
                                     r.color_buffer, r.face_vao, r.msaa_framebuffer)) == glos
        assert (r.face_program, r.position_buffer) == objects[:2]
        again = r.render(sphere_head.positions)
    assert np.array_equal(first, again)


def test_frames_with_their_own_normals(sphere_head, gl_context):
    class Frame:
        positions = sphere_head.positions
        normals = -np.tile(np.array([0.0, 0.0, 1.0], dtype=np.float32), (sphere_head.vertex_count, 1))

    with make(sphere_head, gl_context) as r:
        own = r.render(Frame()).astype(int)
        computed = r.render(sphere_head.positions).astype(int)
    # Normals turned away from the light leave only the ambient term: one dark skin colour
    # across the face, where the computed normals light it from the front.
    points = [(0.0, -0.05, 0.4), (0.0, 0.3, 0.26), (0.3, -0.05, 0.26), (-0.3, -0.05, 0.26)]
    dark = [pixel_at(own, sphere_head, p) for p in points]
    lit = [pixel_at(computed, sphere_head, p) for p in points]
    assert all(np.abs(d - dark[0]).max() <= 1 for d in dark)
    assert np.abs(lit[0] - lit[2]).max() > 10 and lit[0].sum() > dark[0].sum() + 200
    assert np.array_equal(own[0, 0], computed[0, 0])   # the background is not shaded


def test_wrong_frame_shape_is_a_user_error(sphere_head, gl_context):
    with make(sphere_head, gl_context) as r, pytest.raises(UserError, match="positions of shape"):
        r.render(np.zeros((5, 3), dtype=np.float32))


def test_bad_mode_and_size_are_user_errors(sphere_head, gl_context):
    with pytest.raises(UserError, match="render mode"):
        make(sphere_head, gl_context, mode="toon")
    with pytest.raises(UserError, match="image size"):
        make(sphere_head, gl_context, size=(0, 10))


def test_render_into_another_framebuffer(sphere_head, gl_context):
    # What a window does with its screen: draw without reading back, into a target that
    # is not multisampled and has no alpha.
    target = gl_context.framebuffer(color_attachments=[gl_context.renderbuffer(SIZE, 3)])
    with make(sphere_head, gl_context) as r:
        image = r.render(sphere_head.positions)
        r.render_to(target, sphere_head.positions)
        copy = r.on_context(gl_context)
        again = copy.render(sphere_head.positions)
        copy.release()
    shown = np.frombuffer(target.read(components=3), dtype=np.uint8).reshape(SIZE[1], SIZE[0], 3)[::-1]
    target.release()
    assert np.array_equal(shown, image)
    assert np.array_equal(again, image)


def test_defaults_file_colours(sphere_head, gl_context, tmp_path):
    from faces_core.animate.defaults import read_defaults

    path = tmp_path / "faces.defaults"
    path.write_text("BCOLOR 0.0 0.0 1.0\nMATERIAL skin\nCOLOR 0.0 1.0 0.0\n", encoding="utf-8")
    with make(sphere_head, gl_context, colors=read_defaults(path)) as r:
        image = r.render(sphere_head.positions)
    assert tuple(image[0, 0]) == (0, 0, 255)
    front = pixel_at(image, sphere_head, (0.0, -0.05, 0.4))
    assert front[1] > 200 and front[0] < 10 and front[2] < 10   # thesis light: from the front


def test_a_head_without_triangles_is_a_user_error(gl_context):
    from faces_core.head.head import Head

    empty = Head("empty", np.zeros((3, 3), dtype=np.float32), np.zeros((0, 3), dtype=np.int32))
    with pytest.raises(UserError, match="no triangles"):
        Renderer(empty, size=SIZE, ctx=gl_context)


def test_sphere_head_is_well_formed(sphere_head):
    assert sphere_head.triangles.max() < sphere_head.vertex_count
    assert sphere_head.vertex_material.shape == (sphere_head.vertex_count,)
    assert sphere_head.positions[sphere_head.landmarks["pupil_l"], 0] > 0  # the subject's left is +x
