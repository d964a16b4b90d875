# joystick: axis per observed dim, dead zone, deadman button; see docs/teleop.md.
# Indices are those of sensor_msgs/Joy from the joy node, which for ordinary
# gamepads equal the jstest / joydev order the evdev reader uses. Defaults fit
# an Xbox-style pad: left stick, hold LB (button 4) to correct.
joystick:
  ros__parameters:
    # Observed dim i <- axis axes[i] (-1: no axis). The joy node reports
    # stick left and stick up as positive, so dim 0 (e.g. car x, puck x)
    # takes the left stick's horizontal axis flipped (right = more), and
    # dim 1 its vertical axis (up = more).
    axes: [0, 1]
    axis_signs: [-1.0, 1.0]
    dead_zone: 0.5
    enable_button: 4
    joy_topic: joy
    # The joy node repeats its last message at autorepeat_rate (20 Hz);
    # nothing newer than this means the joy node or the pad has gone.
    joy_timeout_s: 0.5
    use_evdev: true
    evdev_device: ""
    evdev_name: ""
    evdev_poll_period_s: 0.01
    reconnect_period_s: 1.0
    status_period_s: 1.0
