rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 230463066553
  files:
  - duration:
      nanoseconds: 230463066553
    message_count: 17286
    path: urban_stop_and_go.mcap
    starting_time:
      nanoseconds_since_epoch: 1718000000001367004
  message_count: 17286
  relative_file_paths:
  - urban_stop_and_go.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1718000000001367004
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 5762
    topic_metadata:
      name: /vehicle/twist
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/TwistWithCovarianceStamped
      type_description_hash: 
        RIHS01_77b67434531e6529b7a0091357b186b6ebdb17fd9ffd3e0c7ce9d3fb11a44563
  - message_count: 11524
    topic_metadata:
      name: /imu/data
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  version: 9
