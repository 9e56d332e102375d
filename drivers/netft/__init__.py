"""ATI Net F/T wrist sensor: the RDT protocol (rdt), the netftapi2.xml calibration
(calibration) and the ForceTorqueSensor over UDP (sensor)."""
from drivers.netft.calibration import Calibration, CalibrationError, fetch_calibration, netftapi2_xml, parse_netftapi2
from drivers.netft.rdt import (
    BIAS,
    BUFFERED,
    REALTIME,
    STOP,
    RdtParseError,
    RdtRecord,
    describe_status,
    pack_record,
    parse_record,
    parse_records,
    parse_request,
    request,
)
from drivers.netft.sensor import NetFtError, NetFtSensor, NetFtStats

__all__ = [
    "BIAS", "BUFFERED", "REALTIME", "STOP", "Calibration", "CalibrationError", "NetFtError", "NetFtSensor",
    "NetFtStats", "RdtParseError", "RdtRecord", "describe_status", "fetch_calibration", "netftapi2_xml",
    "pack_record", "parse_netftapi2", "parse_record", "parse_records", "parse_request", "request",
]
