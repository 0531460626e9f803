cmake_minimum_required(VERSION 3.16)
project(pr2_assembly)

find_package(catkin REQUIRED COMPONENTS
  message_generation std_msgs geometry_msgs trajectory_msgs actionlib_msgs)

catkin_python_setup()

add_message_files(FILES
  ErrorCodes.msg
  TaskStep.msg
  PartPath.msg
  GripperCommand.msg
  MotionSegment.msg
  StepMotion.msg
  PartResult.msg
  HeldGrasp.msg
  JointPositions.msg
  StationView.msg
  BaseMove.msg)

add_service_files(FILES
  PlanTask.srv
  PlanObjectPaths.srv
  PlanArmMotion.srv
  PlanBase.srv
  CommandGripper.srv
  GetPartPoses.srv
  RunUntilSettled.srv
  EvaluateParts.srv
  InjectFault.srv
  UnfastenPart.srv)

add_action_files(FILES FollowJointTrajectory.action)

generate_messages(DEPENDENCIES std_msgs geometry_msgs trajectory_msgs actionlib_msgs)

catkin_package(CATKIN_DEPENDS message_runtime std_msgs geometry_msgs trajectory_msgs actionlib_msgs)

catkin_install_python(PROGRAMS
  scripts/task_planner
  scripts/object_planner
  scripts/arm_planner
  scripts/simulator
  scripts/assemble
  scripts/validate_task
  scripts/make_task
  scripts/bench
  scripts/replay_path
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

install(DIRECTORY launch urdf worlds rviz DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  add_rostest(test/rostest/planners.test)
  add_rostest(test/rostest/assemble.test)
  add_rostest(test/rostest/node_lost.test)
  add_rostest(test/rostest/fasten.test)
  add_rostest(test/rostest/mobile_base.test)
  add_rostest(test/rostest/recovery.test)
  add_rostest(test/rostest/busy.test)
endif()
