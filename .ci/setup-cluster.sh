# Sourced by .ci/run (and by hand: `source .ci/lib.sh; source .ci/setup-cluster.sh`): the
# services of tests/cluster.rs, on 127.0.0.1 only.
#
# - Garage, a real S3-compatible object store (`cargo install garage --locked` when missing):
#   one node, sqlite metadata, replication factor 1, a bucket and a key for the tests. Exports
#   SPECGRAPH_TEST_S3_{ENDPOINT,REGION,BUCKET,KEY_ID,SECRET}.
# - A single-node Slurm cluster (slurm-wlm and munge from Debian): munged, slurmctld and slurmd
#   as root on this host, with its own slurm.conf (proctrack/linuxproc, task/none, no cgroups).
#   Exports SLURM_CONF and SPECGRAPH_TEST_SLURM=1 once `sinfo` shows the node idle.
#
# Each service is stopped by ci_on_exit. Idempotent: what is installed is not installed again,
# and each call starts fresh services in a new state folder.

cluster_setup() {
    local t0=$SECONDS
    local state
    state=$(mktemp -d /tmp/specgraph-cluster.XXXXXX)
    chmod 755 "$state"
    ci_on_exit "rm -rf '$state'"

    # ---- Garage ----
    export PATH="$HOME/.cargo/bin:$PATH"
    if ! command -v garage >/dev/null; then
        # A test server: opt-level 1 spares LLVM work and serves a test bucket as well (measured:
        # 17.5 min on 2 cores with another job running; the default profile took about 15 min
        # on a quiet machine, so the saving is not established).
        echo "ci: cargo install garage 2.5.0 --locked (about 15-18 min on 2 cores, once)"
        CARGO_PROFILE_RELEASE_OPT_LEVEL=1 CARGO_PROFILE_RELEASE_CODEGEN_UNITS=16 \
            CARGO_PROFILE_RELEASE_LTO=false CARGO_PROFILE_RELEASE_DEBUG=false \
            ci_quiet cargo install garage --version 2.5.0 --locked || return 1
    fi
    local g="$state/garage"
    mkdir -p "$g/meta" "$g/data"
    cat >"$g/garage.toml" <<TOML
metadata_dir = "$g/meta"
data_dir = "$g/data"
db_engine = "sqlite"
replication_factor = 1
rpc_bind_addr = "127.0.0.1:3941"
rpc_public_addr = "127.0.0.1:3941"
rpc_secret = "$(head -c 32 /dev/urandom | od -An -tx1 | tr -d ' \n')"

[s3_api]
s3_region = "garage"
api_bind_addr = "127.0.0.1:3940"
root_domain = ".s3.garage.localhost"

[admin]
api_bind_addr = "127.0.0.1:3943"
TOML
    local gc=(garage -c "$g/garage.toml")
    "${gc[@]}" server >"$g/server.log" 2>&1 &
    local gpid=$!
    ci_on_exit "kill $gpid 2>/dev/null; wait $gpid 2>/dev/null"
    local i
    for i in $(seq 1 60); do
        "${gc[@]}" status >/dev/null 2>&1 && break
        sleep 0.5
    done
    if ! "${gc[@]}" status >/dev/null 2>&1; then
        echo "ci: garage did not start:" >&2
        tail -n 30 "$g/server.log" >&2
        return 1
    fi
    local node
    node=$("${gc[@]}" node id -q 2>/dev/null | cut -d@ -f1)
    ci_quiet "${gc[@]}" layout assign -z dc1 -c 1G "$node" || return 1
    ci_quiet "${gc[@]}" layout apply --version 1 || return 1
    ci_quiet "${gc[@]}" bucket create specgraph-test || return 1
    local key
    key=$("${gc[@]}" key create specgraph-test 2>&1) || { echo "$key" >&2; return 1; }
    ci_quiet "${gc[@]}" bucket allow --read --write --owner specgraph-test --key specgraph-test ||
        return 1
    export SPECGRAPH_TEST_S3_ENDPOINT="http://127.0.0.1:3940"
    export SPECGRAPH_TEST_S3_REGION="garage"
    export SPECGRAPH_TEST_S3_BUCKET="specgraph-test"
    SPECGRAPH_TEST_S3_KEY_ID=$(echo "$key" | sed -n 's/^Key ID:[[:space:]]*//p' | head -n1)
    SPECGRAPH_TEST_S3_SECRET=$(echo "$key" | sed -n 's/^Secret key:[[:space:]]*//p' | head -n1)
    export SPECGRAPH_TEST_S3_KEY_ID SPECGRAPH_TEST_S3_SECRET
    if [ -z "$SPECGRAPH_TEST_S3_KEY_ID" ] || [ -z "$SPECGRAPH_TEST_S3_SECRET" ]; then
        echo "ci: could not read the garage key from:" >&2
        echo "$key" >&2
        return 1
    fi
    echo "ci: garage up on $SPECGRAPH_TEST_S3_ENDPOINT, bucket $SPECGRAPH_TEST_S3_BUCKET"

    # ---- Slurm ----
    ci_apt slurm-wlm munge || return 1
    local s="$state/slurm"
    mkdir -p "$s/ctld" "$s/d" "$s/munge"
    chown munge:munge "$s/munge"
    [ -s /etc/munge/munge.key ] || { mungekey --create --force >/dev/null 2>&1 || return 1; }
    # Our own munged on its own socket, so a system munged (if any) is left alone.
    export MUNGE_SOCKET="$s/munge/munge.socket"
    runuser -u munge -- munged --socket="$MUNGE_SOCKET" --pid-file="$s/munge/munged.pid" \
        --log-file="$s/munge/munged.log" --seed-file="$s/munge/seed" --force || return 1
    ci_on_exit "kill \$(cat '$s/munge/munged.pid' 2>/dev/null) 2>/dev/null"
    local host cpus mem
    host=$(hostname -s)
    cpus=$(nproc)
    mem=$(($(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 512))
    cat >"$s/slurm.conf" <<CONF
ClusterName=specgraph
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$MUNGE_SOCKET
CredType=cred/munge
SlurmctldPort=6917
SlurmdPort=6918
StateSaveLocation=$s/ctld
SlurmdSpoolDir=$s/d
SlurmctldPidFile=$s/slurmctld.pid
SlurmdPidFile=$s/slurmd.pid
SlurmctldLogFile=$s/slurmctld.log
SlurmdLogFile=$s/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP OverSubscribe=YES
CONF
    export SLURM_CONF="$s/slurm.conf"
    if ! slurmctld -c -f "$SLURM_CONF" >"$s/ctld.out" 2>&1; then
        echo "ci: slurmctld did not start:" >&2
        cat "$s/ctld.out" "$s/slurmctld.log" 2>/dev/null | tail -n 30 >&2
        return 1
    fi
    ci_on_exit "kill \$(cat '$s/slurmctld.pid' 2>/dev/null) 2>/dev/null"
    if ! slurmd -f "$SLURM_CONF" >"$s/d.out" 2>&1; then
        echo "ci: slurmd did not start:" >&2
        cat "$s/d.out" "$s/slurmd.log" 2>/dev/null | tail -n 30 >&2
        return 1
    fi
    ci_on_exit "kill \$(cat '$s/slurmd.pid' 2>/dev/null) 2>/dev/null"
    for i in $(seq 1 60); do
        sinfo -h -o %T 2>/dev/null | grep -qx idle && break
        sleep 0.5
    done
    if ! sinfo -h -o %T 2>/dev/null | grep -qx idle; then
        echo "ci: the slurm node did not come up idle:" >&2
        sinfo >&2
        tail -n 30 "$s/slurmctld.log" "$s/slurmd.log" >&2
        return 1
    fi
    export SPECGRAPH_TEST_SLURM=1
    echo "ci: slurm up ($host, $cpus CPUs); services ready in $((SECONDS - t0)) s"
}
cluster_setup
