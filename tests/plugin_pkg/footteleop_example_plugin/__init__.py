"""Example footteleop plugin (a lab's own pedal / DAQ and decoder would look like this)."""
