"""A small MJCF biped written for the tests: a robot no robot file knows,
with each piece robot-init needs switchable, so that a model missing one
can be fed to it."""

from __future__ import annotations

from pathlib import Path


def _leg(side: str, y: float, joints: int, foot: str, damping: float) -> str:
    s = side[0].upper()
    names = [f"{s}HipYaw", f"{s}HipRoll", f"{s}HipPitch", f"{s}Knee", f"{s}AnklePitch",
             f"{s}AnkleRoll"][:joints]
    axes = ["0 0 1", "1 0 0", "0 1 0", "0 1 0", "0 1 0", "1 0 0"][:joints]
    feet = {
        "box": '<geom type="box" size="0.09 0.04 0.01" pos="0.02 0 -0.03"/>',
        "capsule": ('<geom type="capsule" size="0.012" fromto="-0.06 0 -0.03 0.11 0 -0.03"/>'
                    '<geom type="capsule" size="0.012" '
                    'fromto="-0.06 0.03 -0.03 -0.06 -0.03 -0.03"/>'),
        "none": "",
    }[foot]
    body = (f'<body name="{side}_shin" pos="0 0 -0.2">'
            '<geom type="capsule" size="0.03" fromto="0 0 0 0 0 -0.2" contype="0" '
            f'conaffinity="0" mass="1"/>'
            f'<body name="{side}_foot" pos="0 0 -0.2">'
            '<geom type="sphere" size="0.02" contype="0" conaffinity="0" mass="0.5"/>'
            f'{feet}</body></body>')
    dmp = f' damping="{damping}"' if damping else ""
    joints_xml = "".join(f'<joint name="{n}" axis="{a}" range="-2 2"{dmp}/>'
                         for n, a in zip(names[:3], axes[:3], strict=True))
    rest = "".join(f'<joint name="{n}" axis="{a}" range="-1.5 2.3"{dmp}/>'
                   for n, a in zip(names[3:4], axes[3:4], strict=True))
    ankle = "".join(f'<joint name="{n}" axis="{a}" range="-1 1"{dmp}/>'
                    for n, a in zip(names[4:], axes[4:], strict=True))
    # the knee on the shin, the ankle on the foot
    body = body.replace(f'<body name="{side}_shin" pos="0 0 -0.2">',
                        f'<body name="{side}_shin" pos="0 0 -0.2">{rest}')
    body = body.replace(f'<body name="{side}_foot" pos="0 0 -0.2">',
                        f'<body name="{side}_foot" pos="0 0 -0.2">{ankle}')
    return (f'<body name="{side}_thigh" pos="0 {y} -0.05">{joints_xml}'
            '<geom type="capsule" size="0.04" fromto="0 0 0 0 0 -0.2" contype="0" '
            f'conaffinity="0" mass="2"/>{body}</body>'), names


def biped(tmp: Path, *, free: bool = True, legs: int = 2, joints: int = 6, foot: str = "box",
          ranges: bool = True, passive_hand: bool = False, coupled: str | None = None,
          pairs: bool = False, damping: float = 0.0) -> str:
    """Write ``tmp/biped.xml`` (a scene with a floor) and return its path.

    ``passive_hand`` adds an unactuated wrist; ``coupled`` an equality on
    it: ``"joint"`` a finger that follows the wrist, ``"connect"`` a
    closed chain. ``pairs`` turns every geom's contact bits off and lists
    the soles' contacts with the floor as explicit pairs instead.
    ``damping`` [N m s] is every leg joint's damper."""
    left, ln = _leg("left", 0.1, joints, foot, damping)
    right, rn = _leg("right", -0.1, joints, foot, damping)
    names = ln + (rn if legs == 2 else [])
    frc = ' forcerange="-60 60"' if ranges else ""
    acts = "".join(f'<position name="{n}" joint="{n}" kp="100"{frc}/>' for n in names)
    hand = ('<body name="hand" pos="0 0.15 0.1"><joint name="wrist" axis="0 1 0" '
            'damping="0.1"/><geom type="sphere" size="0.03" mass="0.2" contype="0" '
            'conaffinity="0"/><body name="finger" pos="0 0 0.05"><joint name="knuckle" '
            'axis="0 1 0"/><geom type="sphere" size="0.01" mass="0.05" contype="0" '
            'conaffinity="0"/></body></body>') if passive_hand else ""
    eq = {None: "", "joint": '<equality><joint joint1="knuckle" joint2="wrist" '
                             'polycoef="0 0.5 0 0 0"/></equality>',
          "connect": '<equality><connect body1="finger" body2="base" anchor="0 0 0"/>'
                     '</equality>'}[coupled]
    xml = f"""<mujoco model="biped">
  <compiler angle="radian"/>
  <option timestep="0.002"/>
  <worldbody>
    <geom name="ground" type="plane" size="0 0 0.05"/>
    <body name="base" pos="0 0 0.5">
      {'<freejoint/>' if free else ''}
      <geom type="box" size="0.08 0.12 0.1" pos="0 0 0.1" mass="8" contype="0" conaffinity="0"/>
      {hand}
      {left}
      {right if legs == 2 else ''}
    </body>
  </worldbody>
  <actuator>{acts}</actuator>
  {eq}
</mujoco>
"""
    if pairs:
        xml = xml.replace('<geom type="box" size="0.09 0.04 0.01"',
                          '<geom contype="0" conaffinity="0" type="box" size="0.09 0.04 0.01"')
        xml = xml.replace('<geom name="ground"', '<geom contype="0" conaffinity="0" name="ground"')
        n = 0
        while 'contype="0" conaffinity="0" type="box"' in xml:
            xml = xml.replace('contype="0" conaffinity="0" type="box"',
                              f'name="sole{n}" type="box"', 1)
            n += 1
        xml = xml.replace('<geom name="sole', '<geom contype="0" conaffinity="0" name="sole')
        xml = xml.replace("</mujoco>", '<contact><pair geom1="sole0" geom2="ground" friction="0.9 '
                          '0.9"/><pair geom1="sole1" geom2="ground" friction="0.9 0.9"/>'
                          "</contact>\n</mujoco>")
    p = tmp / "biped.xml"
    p.write_text(xml)
    return str(p)
