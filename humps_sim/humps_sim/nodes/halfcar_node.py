"""Half-car node: wheel excitation in, the body motion that drives the driver out.

The pipeline's output (``vehicle_response``) carries what the driver stage
reads; every other series of the half-car (heave and pitch accelerations,
tyre forces) goes on the companion topic ``vehicle_series``, built and
published only while something subscribes to it (a recorder with
``--record-series``, the Foxglove bridge, ``humps topics echo``), the way
ROS drivers publish expensive diagnostics.
"""

from humps_msgs.msg import RoadExcitation, VehicleResponse, VehicleSeries
from humps_sim.core import chain
from humps_sim.core.params import VehicleParams
from humps_sim.nodes.common import DataclassParameters, declare_vehicle_name, main_for
from humps_sim.nodes.stage import PipelineStage
from humps_sim.ros import conversions, qos


class HalfCarNode(PipelineStage):
    input_type = RoadExcitation
    output_type = VehicleResponse
    input_topic = qos.ROAD_EXCITATION
    output_topic = qos.VEHICLE_RESPONSE

    def __init__(self):
        super().__init__("halfcar")
        self.vehicle = DataclassParameters(self, "vehicle", VehicleParams)
        self.vehicle_name = declare_vehicle_name(self)
        self.series_publisher = self.create_publisher(VehicleSeries, qos.VEHICLE_SERIES,
                                                       qos.PIPELINE)
        self.ready.watch_output(self.series_publisher)
        self._series = None
        self.get_logger().info(
            f"half-car node: {self.resolve_topic_name(qos.ROAD_EXCITATION)} -> "
            f"{self.resolve_topic_name(qos.VEHICLE_RESPONSE)} (every series on "
            f"{self.resolve_topic_name(qos.VEHICLE_SERIES)} while subscribed)")

    def process(self, msg: RoadExcitation) -> VehicleResponse:
        self._series = None
        if not msg.success:
            return self.failure(msg, msg.error_msg)
        # The road node named the vehicle; a half-car holding another one
        # (a mis-started pipeline) must not compute with its own silently.
        conversions.check_vehicle_name(msg.request.vehicle_name, self.vehicle_name,
                                       "road_excitation.request.vehicle_name")
        vehicle = self.vehicle.snapshot()
        # Every field checked (ParameterError naming it), nothing defaulted; within the
        # budget before the spans are expanded.
        excitation = conversions.excitation_from_msg(msg, vehicle.wheelbase_m,
                                                     self.check_run_memory)
        motion = chain.vehicle_response(vehicle, excitation, msg.request.unilateral_tyre)
        if not motion.success:
            self.get_logger().warning(f"run {msg.run_id}: {motion.message}")
        if self.series_publisher.get_subscription_count() > 0:
            self._series = conversions.vehicle_series_to_msg(motion, msg.request)
        return conversions.motion_to_msg(chain.body_motion(vehicle, motion), msg.request)

    def publish(self, out) -> None:
        super().publish(out)
        if self._series is not None:
            self._series.header.stamp = out.header.stamp
            self.series_publisher.publish(self._series)
            self._series = None

    def failure(self, msg: RoadExcitation, reason: str) -> VehicleResponse:
        return VehicleResponse(run_id=msg.run_id, request=msg.request, success=False,
                               error_msg=reason)


main = main_for(HalfCarNode)
