"""Host tools of the adaptive-rotor HIL rig."""
