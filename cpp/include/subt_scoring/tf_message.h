// Decoders of a serialized tf2_msgs/TFMessage, for the containers offline scoring reads:
// ROS 1's serialization (a ROS 1 bag) and CDR (rosbag2's sqlite3 and MCAP storages).
//
// Both check every length against the bytes they are given and throw
// std::runtime_error naming what does not fit, so a damaged message is an error, never
// a read past its end.
#ifndef SUBT_SCORING_TF_MESSAGE_H
#define SUBT_SCORING_TF_MESSAGE_H

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace subt_scoring
{

// tf2_msgs/TFMessage's MD5 sum, as a ROS 1 bag's connection records name its type
// (test/test_tf_parity.cpp checks it against the message package's).
const char* const kTfMessageMd5 = "94810edda583a504dfda3829e70d7eec";

// One transform of a tf2_msgs/TFMessage, as serialized.
struct SerializedTransform
{
  std::uint32_t sec = 0, nsec = 0;
  std::string parent, child;
  double translation[3] = {0.0, 0.0, 0.0};
  double rotation[4] = {0.0, 0.0, 0.0, 1.0};  // x y z w
};

// ROS 1 (http://wiki.ros.org/msg#Serialization): uint32 count, then per transform the
// header (uint32 seq, uint32 sec, uint32 nsec, string frame_id), string child_frame_id
// and 7 float64; strings are a uint32 length and the bytes; little endian, unaligned.
// Throws when the bytes are not one (too short, lengths that do not fit, bytes left over).
void decodeTfMessage(const std::uint8_t* data, std::size_t size, std::vector<SerializedTransform>& out);

// CDR (OMG DDS-XTypes 1.3, 7.4.3), as rmw writes ROS 2 messages: a 4-byte encapsulation
// header (representation CDR_BE/CDR_LE, or XCDR2's plain CDR2_BE/CDR2_LE), then the
// sequence<TransformStamped> (uint32 count; per transform int32 sec, uint32 nanosec,
// string frame_id, string child_frame_id, 7 float64), each value aligned to its size
// (to 4 at most in XCDR2) from the end of the header; strings are a uint32 length
// counting their terminating NUL, the bytes and the NUL. Throws as decodeTfMessage,
// and on another encapsulation or a stamp before 1970.
void decodeTfMessageCdr(const std::uint8_t* data, std::size_t size, std::vector<SerializedTransform>& out);

}  // namespace subt_scoring

#endif  // SUBT_SCORING_TF_MESSAGE_H
