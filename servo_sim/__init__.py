"""SERVO level (§2.5.2): planar n-link dynamics, PD + CMAC feedforward servo, ROS-free simulator."""

from .controller import ControllerConfig
from .dynamics import ArmDynamics, ArmDynamicsConfig, Contact, link_contacts
from .sim import ServoConfig, ServoSimulator, ServoState

__all__ = ["ArmDynamics", "ArmDynamicsConfig", "Contact", "ControllerConfig", "ServoConfig", "ServoSimulator",
           "ServoState", "link_contacts"]
