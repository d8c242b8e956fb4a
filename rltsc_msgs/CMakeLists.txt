cmake_minimum_required(VERSION 3.16)
project(rltsc_msgs)

find_package(catkin REQUIRED COMPONENTS message_generation std_msgs sensor_msgs)

add_message_files(FILES EnvironmentSpec.msg TrainingProgress.msg EvaluationResult.msg EpisodeStart.msg
  StepRecord.msg EpisodeSummary.msg EpisodeStartV1.msg StepRecordV1.msg)
add_service_files(FILES Step.srv Reset.srv LoadTask.srv GetSpec.srv GetState.srv SetState.srv)
generate_messages(DEPENDENCIES std_msgs sensor_msgs)

catkin_package(CATKIN_DEPENDS message_runtime std_msgs sensor_msgs)
