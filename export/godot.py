"""``sprite.tres``: a Godot 4 SpriteFrames resource, one animation per action.

Each frame with pixels is an ``AtlasTexture`` whose ``region`` is its rectangle in an atlas
page and whose ``margin`` puts the trimmed crop back in its place in the source frame
(``margin.position`` the space left and above it, ``margin.size`` the space it leaves in
width and height), so every frame of an ``AnimatedSprite2D`` is the source frame's size and
the person stands where the footage had them. An animation plays an action's first
occurrence at the footage's rate and loops. The pages are referenced by relative path, so the
folder can be copied anywhere into a Godot project as it is.
"""

from __future__ import annotations


def _fmt(v: float) -> str:
    return repr(float(v)) if not float(v).is_integer() else f"{int(v)}"


def _string(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def sprite_frames_tres(asset, doc: dict, names: list[str]) -> str:
    """The resource's text, for ``sprite.json``'s document ``doc`` (its atlases and regions)."""
    scale = float(doc["scale"])
    src_w = round(doc["sourceSize"]["w"] * scale)
    src_h = round(doc["sourceSize"]["h"] * scale)
    regions = doc["atlasRegion"]
    placement = doc["placement"]
    used: dict[int, str] = {}  # atlas frame -> sub-resource id
    subs = []
    anims = []
    for action in doc["actions"]:
        occ = action["occurrences"]
        frames = []
        if occ:
            s, e = occ[0]
            for i in range(s, e):
                r = regions[i]
                if r is None:
                    continue
                if i not in used:
                    used[i] = f"AtlasTexture_{names[i]}"
                    page, x, y, w, h = r
                    left = round(placement[i][0] * scale)
                    top = round(placement[i][1] * scale)
                    subs.append(
                        f'[sub_resource type="AtlasTexture" id="{used[i]}"]\n'
                        f'atlas = ExtResource("atlas_{page}")\n'
                        f"region = Rect2({x}, {y}, {w}, {h})\n"
                        f"margin = Rect2({left}, {top}, {max(0, src_w - w)}, {max(0, src_h - h)})\n")
                frames.append('{\n"duration": 1.0,\n"texture": SubResource("' + used[i] + '")\n}')
        anims.append('{\n"frames": [' + ", ".join(frames) + '],\n"loop": true,\n"name": &'
                     + _string(action["name"]) + ',\n"speed": ' + _fmt(doc["fps"]) + "\n}")
    pages = sorted({regions[i][0] for i in used})
    head = f'[gd_resource type="SpriteFrames" load_steps={1 + len(pages) + len(subs)} format=3]\n\n'
    ext = "".join(f'[ext_resource type="Texture2D" path={_string(doc["atlases"][p]["image"])} id="atlas_{p}"]\n'
                  for p in pages)
    body = "\n".join(subs)
    return (head + ext + ("\n" if ext else "") + body + ("\n" if body else "")
            + "[resource]\nanimations = [" + ", ".join(anims) + "]\n")
