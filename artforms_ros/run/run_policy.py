"""The policy of a run before any node starts: the task is usable (:func:`check_run_config`),
the output directory is new, continued or replaced (``core.run_dir``, shared with
``artforms experiment``), and the ``ROS_DOMAIN_ID`` is leased (:func:`choose_domain`)."""

from __future__ import annotations

from artforms_ros.core.errors import HierarchyError

__all__ = ["DEFAULT_DOMAINS", "check_run_config", "choose_domain"]


#: the range the default ROS_DOMAIN_ID of a run is leased from
DEFAULT_DOMAINS = (110, 232)


def check_run_config(cfg) -> None:
    """Refuse (TargetError) a run whose task TASK would refuse, before any node starts or any
    file is written: no target usable (not finite, or out of reach within the joint stops)."""
    from artforms_ros.core.sequencer import Sequencer

    from artforms_ros.core.arm import PlanarArm
    from artforms_ros.core.config import require_targets

    require_targets(cfg, "run")
    arm = PlanarArm.from_config(cfg)
    Sequencer(cfg["targets"], segments=1, reachable=lambda p: arm.reachable(p))


def choose_domain(domain_id: int | None):
    """(domain id, lease). A given id is leased exactly (the same lock a chosen one takes, so of
    two runs started together on one id the second is refused at once, the holder named) and
    refused when this package's nodes run there all the same (started by hand); the default is
    leased from DEFAULT_DOMAINS and must have no nodes at all."""
    from artforms_ros.ros.ros_domain import DomainBusyError, domain_nodes, lease_domain, package_nodes

    if domain_id is not None:
        try:
            lease = lease_domain(exact=int(domain_id))
        except DomainBusyError as e:
            raise HierarchyError(str(e)) from None
        ours = package_nodes(domain_nodes(int(domain_id)))
        if ours:
            lease.release()
            raise HierarchyError(f"ROS_DOMAIN_ID {domain_id} already runs {ours} (another artforms run?); two runs "
                                 "on one domain wreck each other: choose another --domain-id")
        return int(domain_id), lease
    try:
        lease = lease_domain(*DEFAULT_DOMAINS, accept=lambda d: not domain_nodes(d))
    except DomainBusyError as e:
        raise HierarchyError(str(e)) from None
    return lease.domain_id, lease
