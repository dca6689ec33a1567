"""tow-sil's node runtime (docs/network.md, "Packages"): ``node`` (rclpy), ``process``,
``protocol``, ``timing``; pure, imported by the cores: ``config``, ``types``."""
