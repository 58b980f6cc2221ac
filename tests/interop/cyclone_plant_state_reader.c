// A Cyclone DDS reader of trep/plant/state built from idl/trep.idl by idlc: prints every sample as
// CSV with the columns and number format of `trep-log export` (%.17g), so a test compares them as text.
// Usage: cyclone_plant_state_reader DOMAIN PARTITION [TIMEOUT_S [TRACE_FILE]]
// It ends a second after the matched writers are gone (the plant exited), or after TIMEOUT_S without any.
#include <dds/dds.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "trep.h"

static volatile sig_atomic_t stop_requested = 0;
static void on_signal(int sig) {
  (void)sig;
  stop_requested = 1;
}

// Loopback only: unicast discovery to the Fast DDS participants' ports on 127.0.0.1, no multicast.
static char* loopback_config(const char* trace_file) {
  static const char* format =
      "<CycloneDDS><Domain id=\"any\">"
      "<General><Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
      "<AllowMulticast>false</AllowMulticast></General>"
      "<Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>"
      // Fast DDS's participants answer our SPDP only: resend often so a graph started after us is found at once.
      "<SPDPInterval>0.2s</SPDPInterval>"
      "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery>"
      "%s</Domain></CycloneDDS>";
  char tracing[512] = "";
  if (trace_file != NULL && *trace_file != '\0')
    snprintf(tracing, sizeof tracing, "<Tracing><Verbosity>finest</Verbosity><OutputFile>%s</OutputFile></Tracing>",
             trace_file);
  const size_t size = strlen(format) + strlen(tracing) + 1;
  char* config = malloc(size);
  if (config != NULL) snprintf(config, size, format, tracing);
  return config;
}

static const char* source_name(trep_PlantSource source) {
  switch (source) {
    case trep_PLANT_SIMULATED: return "PLANT_SIMULATED";
    case trep_PLANT_HARDWARE: return "PLANT_HARDWARE";
  }
  return "?";
}

static void print_header(void) {
  printf("seq,stamp_s,q[0],q[1],q[2],dq[0],dq[1],dq[2],base_x_m,base_dx_m_s,base_ddx_m_s2,ddq[0],ddq[1],ddq[2],"
         "tau_applied[0],tau_applied[1],tau_applied[2],torque_limited,late_commands,source,safe_stop\n");
}

static void print_array(const double* values, int n) {
  for (int i = 0; i < n; ++i) printf(",%.17g", values[i]);
}

static void print_sample(const trep_PlantState* s) {
  printf("%llu,%.17g", (unsigned long long)s->seq, s->stamp_s);
  print_array(s->q, 3);
  print_array(s->dq, 3);
  printf(",%.17g,%.17g,%.17g", s->base_x_m, s->base_dx_m_s, s->base_ddx_m_s2);
  print_array(s->ddq, 3);
  print_array(s->tau_applied, 3);
  printf(",%d,%llu,%s,%d\n", s->torque_limited ? 1 : 0, (unsigned long long)s->late_commands, source_name(s->source),
         s->safe_stop ? 1 : 0);
}

int main(int argc, char** argv) {
  if (argc < 3 || argc > 5) {
    fprintf(stderr, "usage: %s DOMAIN PARTITION [TIMEOUT_S [TRACE_FILE]]\n", argv[0]);
    return 2;
  }
  const dds_domainid_t domain = (dds_domainid_t)strtoul(argv[1], NULL, 10);
  const char* partition = argv[2];
  const double timeout_s = argc > 3 ? strtod(argv[3], NULL) : 30.0;
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);

  char* config = loopback_config(argc > 4 ? argv[4] : NULL);
  const dds_entity_t domain_entity = config != NULL ? dds_create_domain(domain, config) : -1;
  free(config);
  if (domain_entity < 0) {
    fprintf(stderr, "cyclone reader: cannot create domain %u: %s\n", (unsigned)domain, dds_strretcode(domain_entity));
    return 1;
  }
  const dds_entity_t participant = dds_create_participant(domain, NULL, NULL);
  const dds_entity_t topic =
      participant < 0 ? participant : dds_create_topic(participant, &trep_PlantState_desc, "trep/plant/state", NULL, NULL);
  dds_qos_t* subscriber_qos = dds_create_qos();
  dds_qset_partition1(subscriber_qos, partition);
  const dds_entity_t subscriber = topic < 0 ? topic : dds_create_subscriber(participant, subscriber_qos, NULL);
  dds_delete_qos(subscriber_qos);
  // Our stream writers are reliable and volatile: a reliable reader gets every sample after it matched.
  dds_qos_t* reader_qos = dds_create_qos();
  dds_qset_reliability(reader_qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(reader_qos, DDS_DURABILITY_VOLATILE);
  dds_qset_history(reader_qos, DDS_HISTORY_KEEP_ALL, 0);
  const dds_entity_t reader = subscriber < 0 ? subscriber : dds_create_reader(subscriber, topic, reader_qos, NULL);
  dds_delete_qos(reader_qos);
  if (reader < 0) {
    fprintf(stderr, "cyclone reader: cannot create the reader of trep/plant/state: %s\n", dds_strretcode(reader));
    dds_delete(domain_entity);
    return 1;
  }
  dds_set_status_mask(reader, DDS_DATA_AVAILABLE_STATUS | DDS_SUBSCRIPTION_MATCHED_STATUS);
  const dds_entity_t waitset = dds_create_waitset(participant);
  dds_waitset_attach(waitset, reader, reader);

  print_header();
  fflush(stdout);
  unsigned long long received = 0, first_seq = 0, last_seq = 0;
  uint32_t max_matched = 0;
  int matched_now = 0;
  dds_time_t last_matched = 0;
  const dds_time_t deadline = dds_time() + (dds_duration_t)(timeout_s * 1e9);
  void* samples[1] = {NULL};
  dds_sample_info_t infos[1];
  while (!stop_requested) {
    dds_subscription_matched_status_t matched;
    if (dds_get_subscription_matched_status(reader, &matched) == DDS_RETCODE_OK) {
      matched_now = (int)matched.current_count;
      if (matched.current_count > max_matched) max_matched = matched.current_count;
    }
    int taken;
    while ((taken = dds_take(reader, samples, infos, 1, 1)) > 0) {
      if (infos[0].valid_data) {
        const trep_PlantState* s = samples[0];
        if (received == 0) first_seq = s->seq;
        last_seq = s->seq;
        ++received;
        print_sample(s);
      }
      dds_return_loan(reader, samples, taken);
    }
    if (matched_now > 0) last_matched = dds_time();
    // The writer gone for a second (not a blip of discovery): the run is over.
    if (max_matched > 0 && matched_now == 0 && dds_time() - last_matched > DDS_SECS(1)) break;
    if (max_matched == 0 && dds_time() > deadline) break;
    dds_waitset_wait(waitset, NULL, 0, DDS_MSECS(100));
  }
  fflush(stdout);
  if (received == 0) {
    fprintf(stderr, "cyclone reader: no trep/plant/state sample in partition %s on domain %u (%u writers matched)\n",
            partition, (unsigned)domain, (unsigned)max_matched);
  } else {
    fprintf(stderr, "cyclone reader: %llu samples, seq %llu..%llu, %u writers matched\n", received, first_seq, last_seq,
            (unsigned)max_matched);
  }
  dds_delete(domain_entity);
  return received > 0 ? 0 : 1;
}
