"""graspdebris: plan and validate multi-agent grasps of space debris."""

__version__ = "0.1.0"
