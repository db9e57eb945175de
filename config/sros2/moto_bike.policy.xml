<?xml version="1.0" encoding="UTF-8"?>
<!--
  Who may drive the bike: the SROS2 access policy of moto_sim_node (sros2 policy format 0.2.0).
  docs/security.md turns it into a keystore (ros2 security generate_artifacts) and runs each
  node in its enclave (the ROS argument "enclave", e.g. /moto/controller).

  One enclave per role; every profile grants exactly the endpoints its node creates
  (test/test_sros2_policy.py starts the nodes and compares their endpoints in the ROS graph
  with these grants). The safety rules:
    - only /moto/controller may publish moto/command and serve moto/arm;
    - only /moto/operator may publish moto/estop and call moto/arm.
  Nodes with no enclave here cannot join a domain that enforces security: lean_steer_node
  (a bring-up driver without arming), bag_player (it replays moto/command), the ros2 CLI.

  Names, as sros2 resolves them (sros2/policy/templates/dds/permissions.xsl):
    - "imu/data" (relative): in the profile's ns, /imu/data for ns="/";
    - "~/reset" (private): <ns>/<node>/reset, /sim_node/reset;
    - "/clock" (absolute): as it stands.
  Every bike topic is relative, as the nodes name them, so one change of ns moves the policy
  with a bike run under -r __ns:=/bike1 (docs/security.md, "A bike in a namespace"). Absolute
  are only the names the nodes themselves make absolute: /clock, and rclpy's /rosout and
  /parameter_events. Every rclpy node (Jazzy) publishes /rosout and /parameter_events,
  serves ~/get_type_description and, unless it starts none (bike_operator), the six parameter
  services (marked PARAMETER SERVICES below); it subscribes no /parameter_events, and /clock
  only with use_sim_time:=true.
  Names are the names after remapping: remap a node's topics (hardware.launch.py's imu_topic:=
  and so on) and the grants must name the remapped topics.
-->
<policy version="0.2.0">
  <enclaves>

    <enclave path="/moto/controller">
      <!-- the controller: reads the bike's sensors, drives it while armed -->
      <profiles>
        <profile ns="/" node="controller_node">
          <topics subscribe="ALLOW">
            <topic>imu/data</topic>
            <topic>odom</topic>
            <topic>joint_states</topic>
            <topic>moto/estop</topic>
            <!-- deliberate: subscribed only with use_sim_time:=true (the demo, sim_loop) -->
            <topic>/clock</topic>
          </topics>
          <topics publish="ALLOW">
            <topic>moto/command</topic>
            <topic>moto/reference_path</topic>
            <topic>moto/reference</topic>
            <topic>moto/controller_state</topic>
            <topic>diagnostics</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>moto/arm</service>
            <!-- PARAMETER SERVICES (rclpy) -->
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/get_type_description</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>

    <enclave path="/moto/sim">
      <!-- the simulator: the plant, its clock, ground truth and robot model -->
      <profiles>
        <profile ns="/" node="sim_node">
          <topics publish="ALLOW">
            <topic>/clock</topic>
            <topic>imu/data</topic>
            <topic>odom</topic>
            <topic>joint_states</topic>
            <topic>ground_truth/odom</topic>
            <topic>ground_truth/state</topic>
            <topic>tf</topic>
            <topic>tf_static</topic>
            <topic>robot_description</topic>
            <topic>diagnostics</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>moto/command</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/reset</service>
            <service>~/pause</service>
            <!-- PARAMETER SERVICES (rclpy) -->
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/get_type_description</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>

    <enclave path="/moto/drivers">
      <!--
        the bike's drivers: sensors in, motor commands out. A grant holds for the whole
        enclave (DDS checks the enclave's certificate, not the node): add a profile for each
        driver node you run here, for its ~/ services, and its topics if they are not below.
      -->
      <profiles>
        <!-- driver_emulator: the drivers as the bike presents them, for a bench check -->
        <profile ns="/" node="driver_emulator">
          <topics publish="ALLOW">
            <topic>imu/data</topic>
            <topic>odom</topic>
            <topic>joint_states</topic>
            <!-- the emulator's evaluation outputs; on the bike itself, delete these two -->
            <topic>ground_truth/odom</topic>
            <topic>ground_truth/state</topic>
            <topic>diagnostics</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>moto/command</topic>
          </topics>
          <services reply="ALLOW">
            <!-- PARAMETER SERVICES (rclpy) -->
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/get_type_description</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
        </profile>
        <!--
          robot_state_publisher of launch/hardware.launch.py (the robot model, the joint
          links on tf, the sensor mounts on tf_static); the localisation that broadcasts
          odom -> base_footprint on tf runs in this enclave too. Not started by the test (it
          is not part of the pip install): its endpoints are those of Jazzy's
          robot_state_publisher, an rclcpp node (the same seven parameter services).
        -->
        <profile ns="/" node="robot_state_publisher">
          <topics publish="ALLOW">
            <topic>robot_description</topic>
            <topic>tf</topic>
            <topic>tf_static</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>joint_states</topic>
            <!-- rclcpp's TimeSource watches use_sim_time there -->
            <topic>/parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <!-- PARAMETER SERVICES (rclcpp) -->
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/get_type_description</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>

    <enclave path="/moto/operator">
      <!--
        the operator station: the only one that may arm and e-stop the bike. bike_operator
        names its node bike_operator_<pid> (each command is a node of its own), so the profile
        node is a pattern: DDS matches the topics of a permissions file as fnmatch patterns.
      -->
      <profiles>
        <profile ns="/" node="bike_operator_*">
          <services request="ALLOW">
            <service>moto/arm</service>
          </services>
          <topics publish="ALLOW">
            <topic>moto/estop</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>diagnostics</topic>
          </topics>
          <services reply="ALLOW">
            <!-- its node starts no parameter services; rclpy's type description only -->
            <service>~/get_type_description</service>
          </services>
        </profile>
      </profiles>
    </enclave>

    <enclave path="/moto/recorder">
      <!--
        the recorder: reads, never writes, what the contract names. bag_recorder records by
        discovery (every topic with a publisher) unless given topics: under security give it
        its topics (hardware.launch.py does), because a subscription that these grants do not
        cover cannot be created.
      -->
      <profiles>
        <profile ns="/" node="bag_recorder">
          <topics subscribe="ALLOW">
            <topic>imu/data</topic>
            <topic>odom</topic>
            <topic>joint_states</topic>
            <topic>moto/command</topic>
            <topic>moto/estop</topic>
            <topic>moto/reference_path</topic>
            <topic>moto/reference</topic>
            <topic>moto/controller_state</topic>
            <topic>diagnostics</topic>
            <topic>tf</topic>
            <topic>tf_static</topic>
            <topic>robot_description</topic>
            <topic>ground_truth/odom</topic>
            <topic>ground_truth/state</topic>
            <topic>/clock</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <!-- PARAMETER SERVICES (rclpy) -->
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/get_type_description</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>

  </enclaves>
</policy>
