"""Half-car node: wheel excitation in, vehicle response out."""

from humps_msgs.msg import RoadExcitation, VehicleResponse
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
        self.get_logger().info(
            f"half-car node: {self.resolve_topic_name(qos.ROAD_EXCITATION)} -> "
            f"{self.resolve_topic_name(qos.VEHICLE_RESPONSE)}")

    def process(self, msg: RoadExcitation) -> VehicleResponse:
        if not msg.success:
            return self.failure(msg, msg.error_msg)
        # The road node named the vehicle; a half-car holding another one
        # (a mis-started pipeline) must not compute with its own silently.
        conversions.check_vehicle_name(msg.request.vehicle_name, self.vehicle_name,
                                       "road_excitation.request.vehicle_name")
        vehicle = self.vehicle.snapshot()
        # Every field checked (ParameterError naming it), nothing defaulted.
        excitation = conversions.excitation_from_msg(msg, vehicle.wheelbase_m)
        # Within the budget before computing (the message's arrays are views).
        self.check_run_memory(conversions.run_options_of(msg.request, "road_excitation.request"))
        motion = chain.vehicle_response(vehicle, excitation, msg.request.unilateral_tyre)
        if not motion.success:
            self.get_logger().warning(f"run {msg.run_id}: {motion.message}")
        return conversions.motion_to_msg(motion, msg.request)

    def failure(self, msg: RoadExcitation, reason: str) -> VehicleResponse:
        return VehicleResponse(run_id=msg.run_id, request=msg.request, success=False,
                               error_msg=reason)


main = main_for(HalfCarNode)
