"""biped-adrc: output-feedback active disturbance rejection control of biped robots.

The core (this package) holds the robot model, the one control loop, the plugin
interfaces and the registry. It never imports a plugin: plugins are found by name
through entry points (see :mod:`biped_adrc.registry`).
"""

__version__ = "0.1.0"
