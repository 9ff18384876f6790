# What the antenna's engine did at one tick (antenna-hw's protocol/state.rs writes
# this file; a test keeps it equal to the schema the logs carry). SI units: rad, m, N,
# N m, V; NaN: not available. The constants of a bit set are its bits' values.

# control_mode
uint32 CONTROL_MODE_MOTOR_ONLY=0
uint32 CONTROL_MODE_COMPLETE=1
uint32 CONTROL_MODE_INTEGER=2

# reference_source
uint32 REFERENCE_HOLD=0
uint32 REFERENCE_TARGET=1
uint32 REFERENCE_TASK=2
uint32 REFERENCE_FOLLOWED=3

# controller_fault
uint32 CONTROLLER_FAULT_NONE=0
uint32 CONTROLLER_FAULT_NON_FINITE_INPUT=1
uint32 CONTROLLER_FAULT_SATURATED_AZIMUTH=2
uint32 CONTROLLER_FAULT_SATURATED_ATTITUDE=3
uint32 CONTROLLER_FAULT_NON_FINITE_OUTPUT=4

# limit_switches
uint32 LIMIT_AZIMUTH_MIN=1
uint32 LIMIT_AZIMUTH_MAX=2
uint32 LIMIT_ATTITUDE_MIN=4
uint32 LIMIT_ATTITUDE_MAX=8

# sensor_flags
uint32 SENSOR_WRENCH_SATURATED=1
uint32 SENSOR_DETECTORS_REFUSED=2

# detector_fired
uint32 DETECTOR_R=1
uint32 DETECTOR_DR=2
uint32 DETECTOR_S=4
uint32 DETECTOR_DS=8

# contact_state
uint32 CONTACT_FREE=0
uint32 CONTACT_LATCHED=1
uint32 CONTACT_PRESSING=2

# task_phase
uint32 PHASE_NO_TASK=0
uint32 PHASE_POSITION=1
uint32 PHASE_SETTLE=2
uint32 PHASE_ARM=3
uint32 PHASE_APPROACH=4
uint32 PHASE_PRESS=5
uint32 PHASE_HOLD=6
uint32 PHASE_RELEASE=7
uint32 PHASE_RETRACT=8
uint32 PHASE_STEP_UP=9
uint32 PHASE_ABORT=10
uint32 PHASE_DONE=11
uint32 PHASE_STOPPED=12

# task_stop_reason
uint32 STOP_NONE=0
uint32 STOP_DEFLECTION_LIMIT=1
uint32 STOP_OPERATOR=2
uint32 STOP_SAFETY=3
uint32 STOP_SENSOR_FAULT=4
uint32 STOP_CONTROLLER_FAULT=5
uint32 STOP_DETECTOR_NOT_ARMED=6

# command_kind
uint32 COMMAND_NONE=0
uint32 COMMAND_SET_MODE=1
uint32 COMMAND_SET_TARGET=2
uint32 COMMAND_START_TASK=3
uint32 COMMAND_STOP_TASK=4
uint32 COMMAND_STOP_MOTORS=5

# command_refusal
uint32 REFUSAL_ACCEPTED=0
uint32 REFUSAL_VERSION=1
uint32 REFUSAL_UNKNOWN_KIND=2
uint32 REFUSAL_BAD_MODE=3
uint32 REFUSAL_TASK_RUNNING=10
uint32 REFUSAL_NO_TASK=11
uint32 REFUSAL_NON_FINITE_TARGET=12
uint32 REFUSAL_TARGET_OUT_OF_RANGE=13
uint32 REFUSAL_MOVE_TOO_FAST=14
uint32 REFUSAL_CONTROLLER_FAULTED=15
uint32 REFUSAL_TASK_UNAVAILABLE=16
uint32 REFUSAL_BUSY=17

# fault_flags
uint32 FAULT_BIT_CONTROLLER=1
uint32 FAULT_BIT_SATURATED_AZIMUTH=2
uint32 FAULT_BIT_SATURATED_ATTITUDE=4
uint32 FAULT_BIT_SAFETY=8
uint32 FAULT_BIT_CUT=16

# safety_fault
uint32 SAFETY_NONE=0
uint32 SAFETY_LIMIT_SWITCH=1
uint32 SAFETY_CONTROLLER=2
uint32 SAFETY_DEFLECTION=3
uint32 SAFETY_WRENCH_RANGE=4
uint32 SAFETY_NON_FINITE_SENSOR=5
uint32 SAFETY_HARDWARE=6
uint32 SAFETY_OVERRUNS=7
uint32 SAFETY_PANIC=8

# stamp: the sensors' time as the log's time; frame_id: the frame of its positions
std_msgs/Header header
uint32 version
uint32 control_mode
uint32 reference_source
uint32 controller_fault
uint64 tick
uint64 sequence
uint64 publish_time_ns
uint64 deadline_ns
uint64 wake_ns
float64 time_s
float64[2] encoder_rad
float64[3] force_n
float64[3] torque_nm
uint32 limit_switches
uint32 sensor_flags
float64[2] reference_rad
float64[2] reference_rate_rad_s
float64[2] reference_accel_rad_s2
float64[2] motor_reference_rad
float64[2] voltage_v
float64[2] torque_error_nm
float64[2] coupling_torque_nm
float64[2] tip_angles_rad
float64[3] tip_position_m
float64[2] tip_deflection_m
float64[3] observed_tip_position_m
float64[3] observed_tip_velocity_m_s
float64[2] observed_tip_deflection_m
float64 deflection_bound_m
float64[4] detector_signals
uint32 detector_fired
uint32 detector_latched
uint64[4] detector_latched_tick
uint32 contact_state
uint32 task_phase
uint32 task_stop_reason
uint32 taps
float64 contact_arc_length_m
float64[3] contact_point_m
uint64 contact_tick
uint32 command_kind
uint32 command_refusal
uint32 commands
uint32 command_mode
uint64 command_id
float64[2] command_target_rad
float64 command_duration_s
uint32 fault_flags
uint32 safety_fault
uint64 sequence_check
