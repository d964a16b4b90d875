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
    # Session buttons, each one call of a learner service on its press (no
    # deadman needed); -1 leaves an action without a button. Xbox-style pad:
    # A 0, B 1, X 2, Y 3, LB 4, RB 5, back 6, start 7.
    pause_button: 7        # start: ~/pause, the robot holds still; again: resume
    end_episode_button: 1  # B: ~/end_episode, the next one starts
    save_button: 3         # Y: ~/save_models into the learner's checkpoint_dir
    watch_button: 6        # back: ~/set_mode execute (the policy alone); again: back
    learner_node: learner
