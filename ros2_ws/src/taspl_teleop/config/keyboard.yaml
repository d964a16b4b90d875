# keyboard: a key pair per observed dim; see docs/teleop.md.
keyboard:
  ros__parameters:
    # Entry i lists the keys (comma-separated) for observed dim i. Key names:
    # single characters (case-insensitive), up, down, left, right, pageup,
    # pagedown, home, end, insert, delete, space, enter, tab.
    more_keys: ["right,d", "up,w", "pageup,e"]
    less_keys: ["left,a", "down,s", "pagedown,q"]
    # Bytes of one key closer than this are autorepeat (a person cannot tap
    # at 10 Hz): from the second such byte on, the key is held.
    repeat_interval_s: 0.1
    # A held key is released when no autorepeat byte came for this long
    # (autorepeat runs at 20-40 Hz, i.e. every 25-50 ms).
    release_s: 0.12
    tap_timeout_s: 0.5
    poll_period_s: 0.01
    viewer_key_topic: /taspl/viewer_key
    status_period_s: 1.0
    # Session keys, each one call of a learner service; the status line shows
    # the answer. '' leaves an action without a key. They must not be
    # correction keys.
    pause_key: "p"       # ~/pause: the robot holds still, nothing is learned
    end_episode_key: "n" # ~/end_episode: end it now, the next one starts
    save_key: "m"        # ~/save_models into the learner's checkpoint_dir
    watch_key: "x"       # ~/set_mode execute (the policy alone), again: back
    # A held key's autorepeat starts after 250-660 ms: bytes of one session key
    # closer than this are one press (holding p pauses once).
    session_key_debounce_s: 0.7
    learner_node: learner
